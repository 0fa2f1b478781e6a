"""The fast expansion of sampled groups (ehbench.study.rows) against the general per-case path
it replaces (groups._study_case, kept as the reference): the same cases, run ids, listing
JSON, labels, params and given values (their types included), and the same errors, for the
sampled specs of experiments/ and Monte Carlo groups with factors, absolute values, values
out of a field's bounds and rows a cross-field check refuses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ehbench.core.strict import SpecError
from ehbench.sim.case import IdentityTemplate
from ehbench.study import groups, rows
from ehbench.study.bases import parse_controllers
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
BASE = """\
name: t
rig: {preset: paper}
controller:
  kind: nlc
  k_o: 750 1/s
  model: {beta_e: 850 MPa, Cv: 2.75 cm^3/(s*mA*MPa^0.5), C_L: 0.5 cm^3/(s*MPa)}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.15 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.2 s}
groups:
  mc:
    kind: monte_carlo
    n: 400
    seed: 3
    set: {controller.k_o: 700 1/s}
    sample:
"""
#: factors, absolute values, a shared leaf name (beta_e twice), a set value scaled
MIXED = """\
      rig.actuator.beta_e: {dist: normal, mean: 850 MPa, sd: 85 MPa}
      controller.model.Cv:
        {dist: uniform, low: 2.2 cm^3/(s*mA*MPa^0.5), high: 3.3 cm^3/(s*mA*MPa^0.5)}
      rig.specimen.K_s: {dist: lognormal, median: 5 MN/m, sigma: 0.2}
      controller.model.beta_e:
        {dist: truncated_normal, mean: 1.0, sd: 0.3, low: 0.8, high: 1.3, scale: true}
      controller.k_o: {dist: uniform, low: 0.9, high: 1.1, scale: true}
      sim.Ts: {dist: uniform, low: 0.5 ms, high: 1 ms}
"""
#: some draws negative: out of beta_e's bounds (> 0)
OUT_OF_BOUNDS = "      rig.actuator.beta_e: {dist: normal, mean: 200 MPa, sd: 300 MPa}\n"
#: inside V_b's bounds (> 0) but some rows below A_b * stroke / 2 (24.6 cm^3 on the paper rig)
CROSS_FIELD = (
    "      rig.specimen.K_s: {dist: lognormal, median: 5 MN/m, sigma: 0.2}\n"
    "      rig.actuator.V_b: {dist: uniform, low: 20 cm^3, high: 60 cm^3}\n"
)


def _spec(tmp_path: Path, sample: str):
    path = tmp_path / "spec.yaml"
    path.write_text(BASE + sample)
    return load_spec(path)


def _general(spec, monkeypatch) -> list:
    with monkeypatch.context() as m:
        m.setattr(groups, "_sampled_cases", lambda *a: None)
        return groups.expand(spec)


def _same(fast: list, ref: list) -> None:
    assert len(fast) == len(ref)
    for a, b in zip(fast, ref, strict=True):
        assert (a.study, a.position, a.label, a.run_id) == (b.study, b.position, b.label, b.run_id)
        assert a.case_json == b.case_json and a.case == b.case
        assert a.params == b.params and a.given == b.given
        assert [type(v) for _, v in a.given] == [type(v) for _, v in b.given]
        assert [type(v) for _, v in a.params] == [type(v) for _, v in b.params]
        assert a.listing() == b.listing()
        assert a.run_id == a.case.run_id()  # the template against a full to_dict, independently
        assert a.case_json == json.dumps(a.case.to_dict(), sort_keys=True, default=list)


def _uses_fast_path(spec) -> bool:
    blocks = parse_controllers(spec)
    return all(
        groups._sampled_cases(spec, blocks, g, {}) is not None for g in groups.parse_groups(spec)
    )


@pytest.mark.parametrize("name", ["mc.yaml", "gsa.yaml"])
def test_the_sampled_experiments_expand_as_the_general_path(name, monkeypatch):
    if name == "gsa.yaml":
        pytest.importorskip("SALib")
    spec = load_spec(ROOT / "experiments" / name)
    assert _uses_fast_path(spec)
    _same(groups.expand(spec), _general(spec, monkeypatch))


def test_factors_absolute_values_and_shared_leaves_as_the_general_path(tmp_path, monkeypatch):
    spec = _spec(tmp_path, MIXED)
    assert _uses_fast_path(spec)
    fast = groups.expand(spec)
    _same(fast, _general(spec, monkeypatch))
    assert "rig.actuator.beta_e=" in fast[0].label and "controller.model.beta_e=x" in fast[0].label


def test_rows_past_a_block_boundary_as_the_general_path(tmp_path, monkeypatch):
    monkeypatch.setattr(rows, "BLOCK", 7)
    spec = _spec(tmp_path, MIXED)
    _same(groups.expand(spec), _general(spec, monkeypatch))


def _error(spec) -> tuple[list, str]:
    done = []
    with pytest.raises(SpecError) as exc:
        for c in groups.iter_expand(spec):
            done.append(c)
    return done, str(exc.value)


def test_a_value_out_of_bounds_gives_the_general_paths_error(tmp_path, monkeypatch):
    spec = _spec(tmp_path, OUT_OF_BOUNDS)
    assert not _uses_fast_path(spec)  # a column out of bounds: the general path, whole
    done, message = _error(spec)
    with monkeypatch.context() as m:
        m.setattr(groups, "_sampled_cases", lambda *a: None)
        ref_done, ref_message = _error(spec)
    assert message == ref_message and "beta_e" in message and "is not > 0" in message
    _same(done, ref_done)


def test_a_row_refused_by_a_cross_field_check_gives_the_general_paths_error(tmp_path, monkeypatch):
    spec = _spec(tmp_path, CROSS_FIELD)
    assert _uses_fast_path(spec)  # every V_b is > 0: the refusal comes from __post_init__
    done, message = _error(spec)
    with monkeypatch.context() as m:
        m.setattr(groups, "_sampled_cases", lambda *a: None)
        ref_done, ref_message = _error(spec)
    assert message == ref_message and "chamber volume must stay > 0" in message
    assert done  # the rows before the refused one were built the fast way
    _same(done, ref_done)


def test_the_identity_template_tells_values_and_keys_apart(tmp_path):
    """Negative control: the template's texts change with a value's last bit and with the
    order of its keys, so a divergence from Case.identity cannot pass unseen."""
    base = groups.expand(_spec(tmp_path, MIXED))[0].case
    keys = ("rig.actuator.beta_e", "rig.specimen.K_s")
    values = [base.rig.actuator.beta_e, base.rig.specimen.K_s]
    template = IdentityTemplate(base, keys)
    assert template.identity(values, base.label) == base.identity()
    nudged = [values[0] * (1 + 2**-52), values[1]]
    assert template.identity(nudged, base.label)[0] != base.run_id()
    swapped = IdentityTemplate(base, keys[::-1])
    assert swapped.identity(values, base.label) != base.identity()
    with pytest.raises(ValueError, match="not a real-valued field"):
        IdentityTemplate(base, ("controller.kind",))
