"""The fast expansion of sampled and grid groups (ehbench.study.rows) against the general
per-case path it replaces (groups._study_case, kept as the reference): the same cases, run ids,
listing JSON, labels, params and given values (their types included), and the same errors, for
every spec of experiments/ and for Monte Carlo and grid groups with factors, absolute values
(quantity strings), a shared leaf name, the zip and one-at-a-time modes, values out of a field's
bounds, rows a cross-field check refuses and structural keys (which go the general way)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest
import yaml

from ehbench.core.strict import SpecError
from ehbench.sim.case import IdentityTemplate
from ehbench.study import groups, rows
from ehbench.study.bases import parse_controllers
from ehbench.study.noise import Noise, with_seeds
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
        m.setattr(groups, "_grid_cases", lambda *a: None)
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
        m.setattr(groups, "_grid_cases", lambda *a: None)
        ref_done, ref_message = _error(spec)
    assert message == ref_message and "beta_e" in message and "is not > 0" in message
    _same(done, ref_done)


def test_a_row_refused_by_a_cross_field_check_gives_the_general_paths_error(tmp_path, monkeypatch):
    spec = _spec(tmp_path, CROSS_FIELD)
    assert _uses_fast_path(spec)  # every V_b is > 0: the refusal comes from __post_init__
    done, message = _error(spec)
    with monkeypatch.context() as m:
        m.setattr(groups, "_sampled_cases", lambda *a: None)
        m.setattr(groups, "_grid_cases", lambda *a: None)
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
    with pytest.raises(ValueError, match="not a real- or integer-valued field"):
        IdentityTemplate(base, ("controller.kind",))


# --- grid groups ----------------------------------------------------------------------

GRID = BASE.split("groups:")[0] + "groups:\n"
#: absolute quantity strings, plain numbers (an int among them), factors (one on a set value),
#: a shared leaf name (beta_e of the rig and of the controller's model), in each mode
MIXED_GRID = """\
  grid:
    set: {controller.k_o: 700 1/s, rig.specimen.K_s: 4 MN/m}
    vary:
      rig.actuator.beta_e: [800 MPa, "0.9 GPa", 1e9]
      controller.model.beta_e: {scale: [0.8, 1.0, 1.25]}
      controller.k_o: {scale: [0.5, 1.1]}
      sim.Ts: [1 ms, 0.0005]
  zipped:
    mode: zip
    vary:
      rig.valve.Cv1: [2.80 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv2: {values: [2.73 cm^3/(s*mA*MPa^0.5), 2.75e-6]}
      controller.model.Cv: {scale: [0.84, 1.16]}
  oaat:
    mode: one_at_a_time
    vary:
      controller.k_o: [250, 500.5, 2 kHz]
      controller.model.C_L: {scale: [0.5, 2]}
      rig.specimen.K_s: [3 MN/m]
"""


def _grid_fast(spec) -> dict[str, bool]:
    """Group name -> whether the grid fast path builds its cases."""
    blocks = parse_controllers(spec)
    return {
        g.name: groups._grid_cases(spec, blocks, g, {}) is not None
        for g in groups.parse_groups(spec)
        if g.design is None
    }


def _grid_specs() -> list[str]:
    """The spec files of experiments/ with a grid group."""
    names = []
    for path in sorted((ROOT / "experiments").glob("*.yaml")):
        body = yaml.safe_load(path.read_text()).get("groups") or {}
        if any(g.get("kind", "grid") == "grid" for g in body.values()):
            names.append(path.name)
    return names


def test_the_grid_experiments_are_found():
    assert {"robustness.yaml", "claims_map.yaml", "calibration.yaml", "smoke.yaml"} <= set(
        _grid_specs()
    )


@pytest.mark.parametrize("name", _grid_specs())
def test_the_grid_experiments_expand_as_the_general_path(name, monkeypatch):
    spec = load_spec(ROOT / "experiments" / name)
    _same(groups.expand(spec), _general(spec, monkeypatch))


def test_the_robustness_grids_take_the_fast_path_but_where_they_cannot():
    spec = load_spec(ROOT / "experiments" / "robustness.yaml")
    fast = _grid_fast(spec)
    general = {n for n, f in fast.items() if not f}
    raw = spec.doc["groups"]
    # controller.kind is structural, sim.integrator a name: those groups go the general way
    assert general == {
        n for n in raw if {"controller.kind", "sim.integrator"} & set(raw[n]["vary"])
    }
    assert sum(fast.values()) >= 30


def test_grids_with_factors_strings_shared_leaves_and_every_mode(tmp_path, monkeypatch):
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + MIXED_GRID)
    spec = load_spec(path)
    assert _grid_fast(spec) == {"grid": True, "zipped": True, "oaat": True}
    fast = groups.expand(spec)
    _same(fast, _general(spec, monkeypatch))
    assert len(fast) == 3 * 3 * 2 * 2 + 2 + 6
    first = fast[0]
    assert first.label == (
        "grid: rig.actuator.beta_e=800 MPa, controller.model.beta_e=x0.8, k_o=x0.5, Ts=1 ms"
    )
    assert first.given[0] == ("rig.actuator.beta_e", "800 MPa")
    assert first.params[2] == ("controller.k_o", 0.5 * 700.0)  # the factor scales the set value
    oaat = [c for c in fast if c.study == "oaat"]
    assert [c.label for c in oaat][:2] == ["oaat: k_o=250", "oaat: k_o=500.5"]
    assert oaat[0].params == (("controller.k_o", 250.0),) and type(oaat[0].given[0][1]) is int


def _grid_error(tmp_path, monkeypatch, body: str) -> tuple[list, str]:
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + body)
    spec = load_spec(path)
    done, message = _error(spec)
    with monkeypatch.context() as m:
        m.setattr(groups, "_grid_cases", lambda *a: None)
        ref_done, ref_message = _error(spec)
    assert message == ref_message
    _same(done, ref_done)
    return done, message


@pytest.mark.parametrize(
    "values, says",
    [
        ('[800 MPa, "-1 MPa"]', "is not > 0"),  # a bound
        ("[800 MPa, 850]", "did you mean '850 MPa'"),  # a plain number outside plausible
        ("[800 MPa, 850 parsec]", "has units of"),  # a unit of the wrong kind
        ("{scale: [1.0, -0.5]}", "is not > 0"),  # a factor taking the value out of bounds
    ],
)
def test_a_grid_value_refused_gives_the_general_paths_error(tmp_path, monkeypatch, values, says):
    body = (
        f"  bad:\n    vary:\n      controller.k_o: [700, 750]\n"
        f"      rig.actuator.beta_e: {values}\n"
    )
    done, message = _grid_error(tmp_path, monkeypatch, body)
    assert message.startswith("groups.bad.vary.rig.actuator.beta_e") and says in message
    assert len(done) == 1  # (700, 800 MPa) listed, (700, the bad value) raised


def test_a_grid_row_refused_by_a_cross_field_check_gives_the_general_paths_error(
    tmp_path, monkeypatch
):
    # V_b = 30 cm^3 and a 150 mm stroke each alone leave the bottom chamber a volume > 0
    # (base: 40 cm^3, 102 mm, A_b = 4.83 cm^2); together (row 3) the actuator refuses them
    body = (
        "  both:\n    vary:\n      rig.actuator.V_b: [40 cm^3, 30 cm^3]\n"
        "      rig.actuator.stroke: [102 mm, 150 mm]\n"
    )
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + body)
    assert _grid_fast(load_spec(path)) == {"both": True}
    done, message = _grid_error(tmp_path, monkeypatch, body)
    assert message.startswith("groups.both.vary.rig.actuator.stroke[1]")
    assert "chamber volume must stay > 0" in message
    assert len(done) == 3


def test_a_structural_or_name_valued_axis_goes_the_general_way(tmp_path, monkeypatch):
    body = (
        "  kinds:\n    mode: zip\n    vary:\n      controller.kind: [nlc, pid]\n"
        "      sim.Ts: [1 ms, 0.5 ms]\n"
        "  names:\n    vary:\n      sim.integrator: [rk4, reference]\n      sim.Ts: [1 ms]\n"
        "  steps:\n    vary:\n      sim.substeps: [5, 10]\n"
    )
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + body)
    spec = load_spec(path)
    assert _grid_fast(spec) == {"kinds": False, "names": False, "steps": False}
    _same(groups.expand(spec), _general(spec, monkeypatch))


def test_a_one_bit_divergence_of_the_grid_path_is_seen(tmp_path, monkeypatch):
    """Negative control: a fast path whose SI value is off by one ulp fails the comparison."""
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + MIXED_GRID)
    spec = load_spec(path)
    ref = _general(spec, monkeypatch)
    prepare = rows.prepare_grid

    def nudged(base, group):
        axes = prepare(base, group)
        a = axes[-1]
        si = (*a.si[:-1], math.nextafter(a.si[-1], math.inf))
        return [*axes[:-1], rows.GridAxis(a.axis, a.section, a.names, si, a.at_base, a.scale)]

    monkeypatch.setattr(rows, "prepare_grid", nudged)
    with pytest.raises(AssertionError):
        _same(groups.expand(spec), ref)


# --- noise seeds ----------------------------------------------------------------------


def _seeded_reference(noise, sc) -> list:
    """The runs of a family as with_seeds built them before its template: each one's
    to_dict, JSON and hash."""
    out = []
    for k, s in enumerate(noise.values()):
        label = f"{sc.label}, seed={s}"
        sim = dataclasses.replace(sc.case.sim, seed=s)
        case = dataclasses.replace(sc.case, sim=sim, label=label)
        run_id, case_json = case.identity()
        out.append(
            dataclasses.replace(
                sc,
                position=sc.position * noise.seeds + k,
                label=label,
                params=(*sc.params, ("sim.seed", s)),
                given=(*sc.given, ("sim.seed", s)),
                case=case,
                run_id=run_id,
                case_json=case_json,
            )
        )
    return out


def test_seeded_runs_as_each_runs_own_identity(monkeypatch):
    spec = load_spec(ROOT / "experiments" / "robustness.yaml")
    noise = Noise(seeds=3, seed=7)
    families = [c for c in _general(spec, monkeypatch) if c.label.endswith(", seed=0")]
    families = [
        dataclasses.replace(
            c,
            label=c.label.removesuffix(", seed=0"),
            case=dataclasses.replace(c.case, sim=dataclasses.replace(c.case.sim, seed=-1)),
        )
        for c in families
    ]
    fast = list(with_seeds(spec, noise, families))
    ref = [r for sc in families for r in _seeded_reference(noise, sc)]
    _same(fast, ref)
    assert len(fast) == 3 * 56 and fast[0].case.sim.seed == 7


def test_the_identity_template_takes_integer_fields(tmp_path):
    """A template over a real and an integer field gives Case.identity of the changed case,
    and tells an integer's last digit apart (negative control)."""
    base = groups.expand(_spec(tmp_path, MIXED))[0].case
    keys = ("rig.actuator.beta_e", "sim.seed")
    template = IdentityTemplate(base, keys)
    sim = dataclasses.replace(base.sim, seed=12345)
    case = dataclasses.replace(base, sim=sim, label="x")
    assert template.identity([base.rig.actuator.beta_e, 12345], "x") == case.identity()
    assert template.identity([base.rig.actuator.beta_e, 12346], "x")[0] != case.run_id()


def test_groups_alike_share_their_base_and_others_do_not(tmp_path, monkeypatch):
    body = (
        "  a:\n    set: {rig.specimen.K_s: 4 MN/m}\n    vary:\n      controller.k_o: [500, 700]\n"
        "  b:\n    set: {rig.specimen.K_s: 4 MN/m}\n    vary:\n      sim.Ts: [1 ms, 0.5 ms]\n"
        "  c:\n    set: {rig.specimen.K_s: 4e6}\n    vary:\n      sim.Ts: [1 ms]\n"
        "  d:\n    mode: zip\n    set: {rig.specimen.K_s: 4 MN/m}\n    vary:\n"
        "      controller.kind: [nlc, nlc, pid]\n      sim.Ts: [1 ms, 2 ms, 1 ms]\n"
    )
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + body)
    spec = load_spec(path)
    made = []
    real = groups.group_base
    monkeypatch.setattr(groups, "group_base", lambda *a: made.append(a[2].name) or real(*a))
    cases = groups.expand(spec)
    # a and b alike; c's K_s is written otherwise; d: its base for nlc, then for pid
    assert made == ["a", "c", "d", "d"]
    assert cases[2].case.rig == cases[0].case.rig and cases[4].case.rig == cases[0].case.rig
    assert [c.case.controller_kind for c in cases[5:]] == ["nlc", "nlc", "pid"]
    monkeypatch.setattr(groups, "group_base", real)
    _same(cases, _general(spec, monkeypatch))


NOISY = """\
  noisy:
    noise: {seeds: 3, seed: 5}
    set: {rig.sensors.x_noise: 1 um}
    vary:
      rig.sensors.p_noise: [20 kPa, 5 kPa]
      controller.model.beta_e: {scale: [0.9, 1.1]}
  noisy_oaat:
    mode: one_at_a_time
    noise: {seeds: 2}
    set: {rig.sensors.p_noise: 20 kPa}
    vary:
      controller.k_o: [500, 900]
      rig.actuator.V_b: [40 cm^3]
"""


def test_a_noisy_grid_takes_its_seeds_on_the_fast_path(tmp_path, monkeypatch):
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + NOISY)
    spec = load_spec(path)
    assert _grid_fast(spec) == {"noisy": True, "noisy_oaat": True}
    fast = groups.expand(spec)
    _same(fast, _general(spec, monkeypatch))
    assert len(fast) == 4 * 3 + 3 * 2
    assert fast[1].label.endswith(", seed=6") and fast[1].params[-1] == ("sim.seed", 6)
    assert fast[1].case.sim.seed == 6 and fast[1].position == 1


def test_a_noise_free_family_or_a_refused_seeded_row_gives_the_general_paths_error(
    tmp_path, monkeypatch
):
    body = "  quiet:\n    noise: {seeds: 2}\n    vary:\n      rig.sensors.p_noise: [20 kPa, 0 Pa]\n"
    done, message = _grid_error(tmp_path, monkeypatch, body)
    assert message.startswith("groups.quiet.noise") and "noise-free sensors" in message
    assert len(done) == 2  # the seeds of the noisy family
    body = (
        "  both:\n    noise: {seeds: 2}\n    set: {rig.sensors.p_noise: 20 kPa}\n    vary:\n"
        "      rig.actuator.V_b: [40 cm^3, 30 cm^3]\n      rig.actuator.stroke: [102 mm, 150 mm]\n"
    )
    done, message = _grid_error(tmp_path, monkeypatch, body)
    assert "chamber volume must stay > 0" in message and len(done) == 3 * 2


def test_a_row_the_fast_path_hands_over_is_built_the_general_way(tmp_path, monkeypatch):
    """Rows whose objects refuse the fast path (here: every other one, by a stand-in) are
    the general path's, seeds and all, in their places."""
    path = tmp_path / "grid.yaml"
    path.write_text(GRID + NOISY + MIXED_GRID)
    spec = load_spec(path)
    ref = _general(spec, monkeypatch)
    assigned, calls = rows._assigned, []

    def every_other(*a):
        calls.append(1)
        if len(calls) % 2:
            raise ValueError("handed over")
        return assigned(*a)

    monkeypatch.setattr(rows, "_assigned", every_other)
    _same(groups.expand(spec), ref)
    assert len(calls) > 20


def test_a_base_is_not_shared_with_a_group_whose_values_are_only_written_alike(tmp_path):
    """The group bases are memoised by what they are made of, typed: a frequency group's
    computed reference values (SIValue, exempt from the plausibility check) and the same
    numbers written in another group's ``set`` are not alike, so the written ones are
    still checked (0.0005 Hz is below the plausible 1 mHz)."""
    path = tmp_path / "spec.yaml"
    path.write_text(
        BASE.split("groups:")[0]
        + """groups:
  response:
    kind: frequency_response
    controllers: [nlc]
    frequencies: [0.5 mHz]
    amplitudes: [200 N]
    mean: 4 kN
    cycles: 1
  user:
    set: {reference: {kind: sine, offset: 4000.0, amplitude: 200.0, frequency: 0.0005,
                      phase: 0.0, t0: 0.0}}
    vary:
      controller.kind: [nlc]
"""
    )
    with pytest.raises(SpecError, match=r"groups\.user\.set\.reference: .*outside the plausible"):
        groups.expand(load_spec(path))
