"""Study expansion (ehbench.study.groups): modes, scale factors after units, unit strings in grids,
kind switching, labels and run ids, and strict errors with key paths and lines."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from ehbench.control import CONTROLLERS
from ehbench.core.strict import SpecError
from ehbench.study.groups import MAX_CASES, expand, unique_cases
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]

BASE = """\
name: t
rig:
  preset: paper
controller:
  kind: nlc
  k_o: 750 1/s
  model:
    beta_e: 850 MPa
    C_L: 0.5 cm^3/(s*MPa)
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.3 s}
"""

CM3_S_MPA = 1e-6 / 1e6  # 1 cm^3/(s MPa) in m^3/(s Pa), by hand


def _load(tmp_path: Path, text: str, overrides=()):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return load_spec(path, list(overrides))


def _expand(tmp_path: Path, groups: str, extra: str = "", overrides=()):
    return expand(_load(tmp_path, BASE + extra + "groups:\n" + groups, overrides))


def _params(c):
    return dict(c.params)


def test_grid_is_cartesian_first_key_slowest(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  g:
    vary:
      controller.k_o: [500, 1000]
      controller.model.beta_e: [800 MPa, 900 MPa, 1 GPa]
""",
    )
    assert len(cases) == 6
    got = [(_params(c)["controller.k_o"], _params(c)["controller.model.beta_e"]) for c in cases]
    assert got == [
        (500.0, 800e6),
        (500.0, 900e6),
        (500.0, 1e9),
        (1000.0, 800e6),
        (1000.0, 900e6),
        (1000.0, 1e9),
    ]
    assert [c.position for c in cases] == list(range(6))
    assert cases[0].label == "g: k_o=500, beta_e=800 MPa"
    assert all(c.case.controller.k_o == _params(c)["controller.k_o"] for c in cases)
    assert all(
        c.case.controller.model.beta_e == _params(c)["controller.model.beta_e"] for c in cases
    )


def test_zip_takes_lists_together(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  z:
    mode: zip
    vary:
      controller.k_o: [500, 1000, 1500]
      rig.specimen.K_s: [1 MN/m, 2 MN/m, 3 MN/m]
""",
    )
    assert [(c.case.controller.k_o, c.case.rig.specimen.K_s) for c in cases] == [
        (500.0, 1e6),
        (1000.0, 2e6),
        (1500.0, 3e6),
    ]


def test_one_at_a_time_keeps_the_others_at_the_base(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  o:
    mode: one_at_a_time
    vary:
      controller.k_o: [500, 1000]
      controller.model.beta_e: {scale: [0.5, 2, 3]}
""",
    )
    assert len(cases) == 5
    assert [c.case.controller.k_o for c in cases] == [500.0, 1000.0, 750.0, 750.0, 750.0]
    assert [c.case.controller.model.beta_e for c in cases] == [850e6, 850e6, 425e6, 1700e6, 2550e6]
    assert [list(_params(c)) for c in cases] == [["controller.k_o"]] * 2 + [
        ["controller.model.beta_e"]
    ] * 3


def test_scale_multiplies_the_value_after_units(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  b:
    vary:
      controller.model.beta_e: {scale: [0.5, 0.84, 1.25]}
""",
    )
    assert [c.case.controller.model.beta_e for c in cases] == [
        0.5 * 850e6,
        0.84 * 850e6,
        1.25 * 850e6,
    ]
    assert [c.given for c in cases][1] == (("controller.model.beta_e", {"scale": 0.84}),)
    assert cases[1].label == "b: beta_e=x0.84"


def test_scale_is_relative_to_the_groups_set_value(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  b:
    set: {controller.model.beta_e: 1 GPa, controller.k_o: 500}
    vary:
      controller.model.beta_e: {scale: [0.5]}
""",
    )
    (c,) = cases
    assert c.case.controller.model.beta_e == 0.5e9
    assert c.case.controller.k_o == 500.0


def test_scale_is_relative_to_the_absolute_values_of_the_same_case(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  b:
    mode: zip
    vary:
      controller.model.C_L: [1 cm^3/(s*MPa), 2 cm^3/(s*MPa)]
      rig.actuator.C_L: {scale: [1, 1]}
""",
    )
    # the rig's truth is scaled from the rig's own (preset) value, not the controller's
    base = load_spec(tmp_path / "spec.yaml").base.rig.actuator.C_L
    assert [c.case.rig.actuator.C_L for c in cases] == [base, base]


def test_unit_strings_in_grids_are_converted_to_si(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  cl:
    vary:
      controller.model.C_L: ["-0.5 cm^3/(s*MPa)", 0, "1.5 cm^3/(s*MPa)", 2.0e-12]
  ks:
    vary:
      rig.specimen.K_s: [300 kN/m, 5 N/mm]
  ts:
    vary:
      sim.Ts: [0.5 ms, 2 ms]
""",
    )
    cl = [c.case.controller.model.C_L for c in cases[:4]]
    assert cl == pytest.approx([-0.5 * CM3_S_MPA, 0.0, 1.5 * CM3_S_MPA, 2e-12], rel=1e-12)
    assert [c.case.rig.specimen.K_s for c in cases[4:6]] == pytest.approx([3e5, 5e3], rel=1e-12)
    assert [c.case.sim.Ts for c in cases[6:]] == pytest.approx([5e-4, 2e-3], rel=1e-12)
    assert cases[0].label == "cl: C_L=-0.5 cm^3/(s*MPa)"
    assert _params(cases[0])["controller.model.C_L"] == cl[0]  # params are SI


def test_the_rig_truth_is_varied_like_the_controller(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  k:
    vary:
      rig.specimen.K_s: {scale: [0.5, 2]}
""",
    )
    base = load_spec(tmp_path / "spec.yaml").base
    assert [c.case.rig.specimen.K_s for c in cases] == [
        0.5 * base.rig.specimen.K_s,
        2 * base.rig.specimen.K_s,
    ]
    assert all(c.case.controller == base.controller for c in cases)


def test_same_case_in_two_groups_has_one_run_id(tmp_path):
    cases = _expand(
        tmp_path,
        """\
  ko:
    vary: {controller.k_o: [500, 750]}
  beta:
    vary: {controller.model.beta_e: {scale: [1.0, 0.5]}}
""",
    )
    base = load_spec(tmp_path / "spec.yaml").base
    nominal = [c for c in cases if c.run_id == base.run_id()]
    assert [c.label for c in nominal] == ["ko: k_o=750", "beta: beta_e=x1"]
    assert len(unique_cases(cases)) == 3
    assert len({c.run_id for c in cases}) == 3
    # the run id is the content hash: labels excluded, any value included
    assert cases[1].case.run_id() == cases[2].case.run_id()
    assert cases[0].run_id != cases[1].run_id


def test_no_groups_is_the_base_case_alone(tmp_path):
    spec = _load(tmp_path, BASE)
    (c,) = expand(spec)
    assert (c.study, c.label, c.params) == ("base", "base", ())
    assert c.run_id == spec.base.run_id()


def test_group_without_vary_is_one_case_with_its_set(tmp_path):
    (c,) = _expand(tmp_path, "  soft:\n    set: {rig.specimen.K_s: 1 MN/m}\n")
    assert c.label == "soft"
    assert c.case.rig.specimen.K_s == 1e6


def test_kind_switch_uses_the_controllers_block(tmp_path, monkeypatch):
    monkeypatch.setitem(CONTROLLERS, "nlc_copy", CONTROLLERS["nlc"])
    cases = _expand(
        tmp_path,
        """\
  cmp:
    mode: zip
    vary:
      controller.kind: [nlc, nlc_copy, nlc_copy]
      controller.k_o: [800, 900, 1000]
  other:
    set: {controller.kind: nlc_copy}
""",
        extra="controllers:\n  nlc_copy: {k_o: 300, model: {beta_e: 1 GPa}}\n",
    )
    assert [c.controller for c in cases] == ["nlc", "nlc_copy", "nlc_copy", "nlc_copy"]
    assert [c.case.controller.k_o for c in cases] == [800.0, 900.0, 1000.0, 300.0]
    # the nlc case keeps the base controller section; nlc_copy takes its block
    assert cases[0].case.controller.model.beta_e == 850e6
    assert [c.case.controller.model.beta_e for c in cases[1:]] == [1e9] * 3
    assert cases[0].label == "cmp: kind=nlc, k_o=800"
    assert len({c.run_id for c in cases}) == 4


def test_overrides_reach_groups(tmp_path):
    cases = _expand(
        tmp_path,
        "  ko:\n    vary: {controller.k_o: [500, 750]}\n",
        overrides=["groups.ko.vary.controller.k_o=[100, 200, 300]"],
    )
    assert [c.case.controller.k_o for c in cases] == [100.0, 200.0, 300.0]


def _registered(doc: dict) -> dict:
    """The robustness spec with only the controllers this build has (others are in work)."""
    kinds = doc["groups"]["comparison"]["vary"]["controller.kind"]
    doc["groups"]["comparison"]["vary"]["controller.kind"] = [k for k in kinds if k in CONTROLLERS]
    doc["controllers"] = {k: v for k, v in doc.get("controllers", {}).items() if k in CONTROLLERS}
    return doc


def test_robustness_spec_has_the_papers_groups(tmp_path):
    doc = yaml.safe_load((ROOT / "experiments" / "robustness.yaml").read_text())
    assert doc["groups"]["comparison"]["vary"]["controller.kind"] == ["nlc", "pid", "lsfi"]
    path = tmp_path / "robustness.yaml"
    path.write_text(yaml.safe_dump(_registered(doc)))
    cases = expand(load_spec(path))
    by = {
        name: [c for c in cases if c.study == name]
        for name in dict.fromkeys(c.study for c in cases)
    }
    assert [c.case.controller.k_o for c in by["ko"]] == [
        250.0,
        500.0,
        750.0,
        1000.0,
        1500.0,
        2000.0,
    ]
    assert [c.case.controller.model.beta_e / 850e6 for c in by["beta_e"]] == pytest.approx(
        [0.5, 0.75, 0.84, 1.0, 1.25, 1.5], rel=1e-12
    )
    assert [c.case.controller.model.Cv / 2.75e-6 for c in by["cv"]] == pytest.approx(
        [0.75, 0.84, 1.0, 1.16, 1.25], rel=1e-12
    )
    assert [c.case.controller.model.C_L / CM3_S_MPA for c in by["cl"]] == pytest.approx(
        [-0.5, 0.0, 0.5, 1.0, 1.5], rel=1e-12, abs=1e-12
    )
    nominal = load_spec(path).base.run_id()
    for name in ("ko", "beta_e", "cv", "cl"):  # the nominal case is in every sweep, run once
        assert sum(c.run_id == nominal for c in by[name]) == 1, name


def test_smoke_spec_expands():
    cases = expand(load_spec(ROOT / "experiments" / "smoke.yaml"))
    assert 3 <= len(cases) <= 8
    assert {c.controller for c in cases} == {"nlc"}
    assert all(c.case.sim.duration <= 0.5 for c in cases)


def _line(text: str, needle: str) -> int:
    return next(j + 1 for j, ln in enumerate(text.splitlines()) if needle in ln)


# (groups text, extra top-level text, exact start of the message, a part of the rest,
#  a needle whose line the message must cite, or None)
BAD = [
    (
        "  ko:\n    varyy: {controller.k_o: [1]}\n",
        "",
        "groups.ko.varyy: unknown key",
        "expected one of description, mode, vary, set",
        "varyy",
    ),
    (
        "  ko:\n    mode: cartesian\n    vary: {controller.k_o: [1]}\n",
        "",
        "groups.ko.mode: 'cartesian' is not one of grid, zip, one_at_a_time",
        "",
        "cartesian",
    ),
    (
        "  ko:\n    vary:\n      controller.k_o: []\n",
        "",
        "groups.ko.vary.controller.k_o: is an empty list",
        "empty grid",
        "controller.k_o",
    ),
    (
        "  z:\n    mode: zip\n    vary:\n      controller.k_o: [1, 2]\n      sim.Ts: [1 ms]\n",
        "",
        "groups.z.vary: zip needs lists of equal length",
        "controller.k_o: 2, sim.Ts: 1",
        "vary",
    ),
    (
        "  s:\n    vary:\n      sim.integrator: {scale: [2]}\n",
        "",
        "groups.s.vary.sim.integrator.scale[0]: scale needs a real-valued field",
        "is str",
        "sim.integrator",
    ),
    (
        "  s:\n    vary:\n      rig.valve.spool_dynamics: {scale: [2]}\n",
        "",
        "groups.s.vary.rig.valve.spool_dynamics.scale[0]: scale needs a real-valued field",
        "is bool",
        "spool_dynamics",
    ),
    (
        "  s:\n    vary:\n      sim.substeps: {scale: [2]}\n",
        "",
        "groups.s.vary.sim.substeps.scale[0]: scale needs a real-valued field",
        "is int",
        "substeps",
    ),
    (
        "  b:\n    vary:\n      controller.model.beta: [1 GPa]\n",
        "",
        "groups.b.vary.controller.model.beta[0]: controller.model.beta: unknown key",
        "expected one of beta_e",
        "controller.model.beta",
    ),
    (
        "  b:\n    vary:\n      controller.model.beta: {scale: [0.5]}\n",
        "",
        "groups.b.vary.controller.model.beta.scale[0]: controller.model.beta: unknown key",
        "beta_e",
        "controller.model.beta",
    ),
    (
        "  b:\n    vary:\n      ctrl.k_o: [1]\n",
        "",
        "groups.b.vary.ctrl.k_o: expected a dotted key starting with one of rig, controller",
        "'ctrl.k_o'",
        "ctrl.k_o",
    ),
    (
        "  ko:\n    vary:\n      controller.k_o: [500, fast]\n",
        "",
        "groups.ko.vary.controller.k_o[1]: controller.k_o: cannot read 'fast'",
        "[1/s]",
        "fast",
    ),
    (
        "  ko:\n    vary:\n      controller.k_o: [5 m]\n",
        "",
        "groups.ko.vary.controller.k_o[0]: controller.k_o: '5 m' has units of m",
        "[1/s]",
        "5 m",
    ),
    (
        "  b:\n    vary:\n      controller.model.beta_e: [-1 MPa]\n",
        "",
        "groups.b.vary.controller.model.beta_e[0]: controller.model.beta_e: -1000000.0 is not > 0",
        "[Pa]",
        "-1 MPa",
    ),
    (
        "  b:\n    vary:\n      controller.model.beta_e: {scale: [1, -0.5]}\n",
        "",
        "groups.b.vary.controller.model.beta_e.scale[1]: controller.model.beta_e: -425000000.0 "
        "is not > 0",
        "[Pa]",
        "-0.5",
    ),
    (
        "  b:\n    vary:\n      controller.model.beta_e: {scale: [big]}\n",
        "",
        "groups.b.vary.controller.model.beta_e.scale[0]: a scale factor must be a finite number",
        "'big'",
        "big",
    ),
    (
        "  ko:\n    vary:\n      controller.k_o: 500\n",
        "",
        "groups.ko.vary.controller.k_o: expected a list of values",
        "got 500",
        "controller.k_o",
    ),
    (
        "  ko:\n    vary:\n      controller.k_o: {range: [1, 2]}\n",
        "",
        "groups.ko.vary.controller.k_o: expected {values: [...]} or {scale: [...]}",
        "range",
        "range",
    ),
    ("  - ko\n", "", "groups: expected a mapping of group name -> group", "['ko']", "groups"),
    ("  {}\n", "", "groups: is empty", "leave it out", "groups"),
    (
        "  c:\n    vary:\n      controller.kind: [nlc, fuzzy]\n",
        "",
        "groups.c.vary.controller.kind[1]: controller.kind: 'fuzzy' is not one of",
        "nlc",
        "fuzzy",
    ),
    (
        "  c:\n    vary: {controller.k_o: [1]}\n",
        "controllers:\n  fuzzy: {}\n",
        "controllers.fuzzy: 'fuzzy' is not one of",
        "nlc",
        "fuzzy",
    ),
    (
        "  g:\n    set: {controller.k_x: 1}\n",
        "",
        "groups.g.set.controller.k_x: controller.k_x: unknown key",
        "expected one of k_o",
        "k_x",
    ),
    (
        "  g:\n    set: {controller.k_o: 1}\n    vary: {controller.k_o: [2]}\n",
        "",
        "groups.g.set.controller.k_o: is also varied in groups.g.vary",
        "",
        "set: {controller.k_o",
    ),
    (
        "  bad name:\n    vary: {controller.k_o: [1]}\n",
        "",
        "groups.bad name: a group name uses letters, digits",
        "",
        "bad name",
    ),
    ("  ko: 5\n", "", "groups.ko: expected a mapping with vary/mode/set", "got 5", "ko: 5"),
    (
        "  ts:\n    vary: {sim.Ts: [1 ms, 0]}\n",
        "",
        "groups.ts.vary.sim.Ts[1]: sim.Ts: 0.0 is not > 0",
        "[s]",
        "sim.Ts",
    ),
    (
        "  k:\n    vary: {controller.kind: {scale: [1]}}\n",
        "",
        "groups.k.vary.controller.kind.scale[0]: scale needs a real-valued field",
        "is a name",
        "controller.kind",
    ),
    (
        "  ko:\n    description: 5\n",
        "",
        "groups.ko.description: expected a string",
        "got 5",
        "description",
    ),
    (
        "  ko:\n    vary: {controller.k_o: [1]}\n  ko:\n    vary: {controller.k_o: [2]}\n",
        "",
        "groups.ko: duplicate key (lines",
        "",
        None,
    ),
    (
        "  d:\n    vary: {reference.t_off: [0.01 s]}\n",
        "",
        "groups.d.vary.reference.t_off[0]: reference.t_off:",
        "t_on",
        "reference.t_off",
    ),
]


@pytest.mark.parametrize(
    ("groups", "extra", "start", "part", "needle"),
    BAD,
    ids=[re.sub(r"\W+", "_", b[2][:48]) for b in BAD],
)
def test_bad_group(tmp_path, groups, extra, start, part, needle):
    text = BASE + extra + "groups:\n" + groups
    with pytest.raises(SpecError) as err:
        _expand(tmp_path, groups, extra)
    msg = str(err.value)
    assert msg.startswith(start), msg
    assert part in msg[len(start) :], msg
    if needle is not None:
        assert msg.endswith(f"(line {_line(text, needle)})"), msg
    assert "\n" not in msg


def test_bad_field_in_a_controllers_block(tmp_path, monkeypatch):
    monkeypatch.setitem(CONTROLLERS, "nlc_copy", CONTROLLERS["nlc"])
    extra = "controllers:\n  nlc_copy:\n    k_x: 3\n"
    with pytest.raises(SpecError, match=r"^controllers\.nlc_copy\.k_x: unknown key .*\(line 14\)$"):
        _expand(tmp_path, "  c:\n    vary: {controller.kind: [nlc_copy]}\n", extra)


def test_bad_value_in_a_kind_block_used_by_a_group(tmp_path, monkeypatch):
    monkeypatch.setitem(CONTROLLERS, "nlc_copy", CONTROLLERS["nlc"])
    # valid alone, invalid together with the group's set: the error points at the set
    with pytest.raises(
        SpecError,
        match=r"^groups\.c\.set\.controller\.k_o: controller\.k_o: "
        r"-1\.0 is not > 0",
    ):
        _expand(tmp_path, "  c:\n    set: {controller.kind: nlc_copy, controller.k_o: -1}\n")


def test_too_many_cases(tmp_path):
    big = ", ".join(["1"] * 1001)
    groups = f"  g:\n    vary:\n      controller.k_o: [{big}]\n      sim.substeps: [{big}]\n"
    assert 1001 * 1001 > MAX_CASES
    with pytest.raises(SpecError, match=r"^groups: expand to 1002001 cases, more than"):
        _expand(tmp_path, groups)


def test_unknown_top_key_and_base_errors_cite_the_line(tmp_path):
    with pytest.raises(SpecError, match=r"^group: unknown key .*\(line 12\)$"):
        _load(tmp_path, BASE + "group:\n  ko: {}\n")
    with pytest.raises(SpecError, match=r"^controller\.k_o: -3\.0 is not > 0.*\(line 6\)$"):
        _load(tmp_path, BASE.replace("k_o: 750 1/s", "k_o: -3"))
