"""The claims map (docs/claims-map.md): experiments/claims_map.yaml is generated and not
stale; the matrices are built from stored verdicts (a verdict flipped flips its cell);
the onset gain is searched, stored and read back per rig variant; the report writes the
map without figures."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pytest
from typer.testing import CliRunner

from ehbench import store
from ehbench.analysis.claims import ClaimResult, parse_set
from ehbench.cli import app
from ehbench.report import matrix as mx
from ehbench.study.groups import expand
from ehbench.study.spec import load_spec

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def gen() -> ModuleType:
    return _load("make_claims_map")


# --- the generator ---------------------------------------------------------------------------


def test_generator_is_deterministic_and_check_detects_staleness(gen, tmp_path):
    assert gen.render() == gen.render()
    assert gen.TARGET.read_text() == gen.render(), "run experiments/make_claims_map.py"
    assert gen.main(["--check"]) == 0
    stale = tmp_path / "m.yaml"
    stale.write_text(gen.render().replace('"10 MN/m"', '"11 MN/m"', 1))
    assert gen.main(["--check", "-o", str(stale)]) == 1
    assert gen.main(["--check", "-o", str(tmp_path / "missing.yaml")]) == 1
    out = tmp_path / "w.yaml"
    assert gen.main(["-o", str(out)]) == 0 and gen.main(["--check", "-o", str(out)]) == 0


def test_every_point_runs_the_full_claims_set(gen):
    cases = expand(load_spec(gen.TARGET, ()))
    sets: dict[str, set[str]] = {}
    for c in cases:
        parsed = parse_set(c.study)
        assert parsed is not None and parsed[1].startswith("@"), c.study
        sets.setdefault(parsed[1], set()).add(parsed[0])
    names = [v.name for v in gen.variants()]
    assert list(sets) == [f"@{n}" for n in names] and names[0] == "nominal"
    assert all(groups == set(gen.GROUPS) for groups in sets.values())
    n_axis = sum(len(gen._points(a)) for a in gen.AXES)
    n_grid = math.prod(len(v) for _, v in gen.GRID)
    assert len(names) == 1 + n_axis + n_grid


def test_axes_stay_inside_their_ranges_and_the_grid_names_their_points(gen):
    ks = next(a for a in gen.AXES if a.name == gen.STIFF)
    assert ks.keys == ("rig.specimen.K_s",)
    assert {gen._si(v, ks.unit) for _, v in ks.values} >= {1e6, 30e6}  # the 1-30 MN/m
    for ax in (a for a in gen.AXES if a.unit != gen.CHOICE):  # a choice has no range
        tol = 1e-9 * max(abs(ax.lo), abs(ax.hi))  # 30 cm^3 is 3.0000000000000004e-05 m^3
        assert all(ax.lo - tol <= gen._si(v, ax.unit) <= ax.hi + tol for _, v in ax.values)
    bad = dataclasses.replace(ks, values=(("Ks_40MN", "40 MN/m"),))  # negative control
    with pytest.raises(ValueError, match="outside"):
        gen.variants((bad,), ())
    with pytest.raises(ValueError, match="not among"):
        gen.variants(gen.AXES, ((gen.STIFF, ("Ks_7MN",)),))
    grid = [v for v in gen.variants() if v.comment.startswith("grid")]
    assert all({k for k, _ in v.sets} >= {"rig.specimen.K_s", "rig.friction.F_c"} for v in grid)


def test_one_line_adds_an_axis(gen):
    extra = gen._ax("m_p", "moving mass", ("rig.actuator.m_p",), [("mp_20kg", "20 kg")],
                    5.0, 20.0, "kg", "moving mass 5 to 20 kg")  # fmt: skip
    vs = gen.variants((*gen.AXES, extra), gen.GRID)
    assert [v.name for v in vs if v.sets == (("rig.actuator.m_p", "20 kg"),)] == ["mp_20kg"]
    # a categorical axis: no range, the preset's own choice skipped (today's integrator)
    pts = [("int_rk4", "rk4"), ("int_ref", "reference")]
    choice = gen._ax("integ", "integrator", ("sim.integrator",), pts, 0.0, 0.0, gen.CHOICE, "")
    assert [v.name for v in gen.variants((choice,), ())] == ["nominal", "int_ref"]


# --- the matrices, from stored verdicts ------------------------------------------------------

SPEC = """\
name: m
groups:
  comparison@nominal: {vary: {controller.kind: [nlc]}}
  ko@nominal: {vary: {controller.k_o: [750]}}
  comparison@a1: {set: {rig.specimen.K_s: "1 MN/m"}, vary: {controller.kind: [nlc]}}
  ko@a1: {set: {rig.specimen.K_s: "1 MN/m", controller.kind: nlc}, vary: {controller.k_o: [750]}}
  comparison@a30: {set: {rig.specimen.K_s: "30 MN/m"}, vary: {controller.kind: [nlc]}}
  comparison@f0: {set: {rig.friction.F_c: "0 N", rig.friction.F_s: "0 N"}, vary: {}}
  comparison@a1f0:
    set: {rig.specimen.K_s: "1 MN/m", rig.friction.F_c: "0 N", rig.friction.F_s: "0 N"}
    vary: {}
"""
PRESET = {"rig": {"specimen": {"K_s": 5e6}, "friction": {"F_c": 30.0, "F_s": 30.0}}}


@dataclass(frozen=True)
class _Onset:
    k_onset: float
    k_lo: float
    k_hi: float
    criterion: str = ""
    n_runs: int = 9


def _res(cid: str, holds: bool | None, onset: _Onset | None = None) -> ClaimResult:
    return ClaimResult(cid, "", "", "", holds, {}, f"detail {cid}", onset)


def _sets(**flip: bool) -> dict[str, list[ClaimResult]]:
    out = {}
    for k, s in enumerate(["@nominal", "@a1", "@a30", "@f0", "@a1f0"]):
        on = _Onset(1000.0 + k, 990.0, 1010.0)
        out[s] = [_res("C1", True), _res("C2", flip.get(s[1:], False)), _res("C7", None, on)]
    return out


def _maps(sets):
    return mx.claims_map(SPEC, sets, mx.lookup(PRESET))


def test_axes_and_grid_are_inferred_from_the_set_keys():
    assert mx.variant_keys(SPEC)["@a1"] == {"rig.specimen.K_s": "1 MN/m"}  # ko's own key out
    ks, fc, grid = _maps(_sets())
    assert ks.keys == ("rig.specimen.K_s",) and not ks.grid
    assert [c.label for c in ks.columns] == ["1 MN/m", "5 MN/m (preset)", "30 MN/m"]
    assert [c.suffix for c in ks.columns] == ["@a1", "@nominal", "@a30"]
    assert fc.keys == ("rig.friction.F_c", "rig.friction.F_s")
    assert [c.suffix for c in fc.columns] == ["@f0", "@nominal"]
    assert grid.grid == (("rig.specimen.K_s",), ("rig.friction.F_c", "rig.friction.F_s"))
    assert [c.suffix for c in grid.columns] == ["@a1f0", "@a1", "@f0", "@nominal"]
    assert mx.claims_map("name: x\ngroups: {ko: {vary: {}}}\n", _sets()) == []  # no variants
    hose = "name: h\ngroups:\n  ko@nominal: {}\n  ko@off: {set: {rig.supply.lines: false}}\n"
    (m,) = mx.claims_map(hose, {"@nominal": [], "@off": []}, lambda _k: True)
    assert [c.label for c in m.columns] == ["False", "True (preset)"]
    model = "name: f\ngroups:\n  ko@nominal: {}\n  ko@t: {set: {rig.friction.model: tanh}}\n"
    (m,) = mx.claims_map(model, {"@nominal": [], "@t": []}, lambda _k: "lugre")
    assert [c.label for c in m.columns] == ["tanh", "lugre (preset)"]


def test_a_flipped_verdict_flips_its_cell_and_only_it():
    before = _maps(_sets())[0].rows(_sets())
    after = _maps(_sets(a30=True))[0].rows(_sets(a30=True))
    assert before[1] == ("C2", "fails", "fails", "fails")
    assert after[1] == ("C2", "fails", "fails", "holds")
    assert [r for r in after if r[0] != "C2" and r[0] != "claims that hold"] == [
        r for r in before if r[0] != "C2" and r[0] != "claims that hold"
    ]
    assert after[-2] == ("claims that hold", "1 of 3", "1 of 3", "2 of 3")
    assert after[2] == ("C7", "undecided", "undecided", "undecided")


def test_onset_per_column_and_a_point_not_run():
    sets = _sets()
    ks = _maps(sets)[0]
    assert ks.rows(sets)[-1] == ("k_onset [1/s]", "1001", "1000", "1002")
    sets["@a30"][2] = _res("C7", None, _Onset(math.inf, 1e5, math.inf))
    assert ks.rows(sets)[-1][-1] == "> 100000"
    sets["@a30"][2] = _res("C7", None, _Onset(0.0, 0.0, 1.0))
    assert ks.rows(sets)[-1][-1] == "<= 1"
    del sets["@a1f0"]  # a grid point not in the file: its column shows '-'
    grid = mx.claims_map(SPEC, {**sets, "@a1f0": []}, mx.lookup(PRESET))[-1]
    grid = dataclasses.replace(grid, columns=tuple(dataclasses.replace(c, suffix=None)
                               if c.suffix == "@a1f0" else c for c in grid.columns))  # fmt: skip
    assert grid.rows(sets)[0][1] == "-" and grid.rows(sets)[-1][1] == "-"
    header, rows = mx.grid_summary(grid, sets)
    assert header[0] == "K_s (down) / F_c = F_s (across)" and len(rows) == 2
    assert rows[1][2] == "1 of 3 hold, k_onset 1000"  # preset x preset


def test_markdown_and_html_show_the_matrices():
    sets = _sets(a1=True)
    md = mx.map_markdown(_maps(sets), sets)
    assert md.startswith(f"## {mx.MAP_TITLE}") and "| C2 | holds | fails | fails |" in md
    page = mx.map_html(_maps(sets), sets)
    assert 'class="holds" title="detail C2"><a href="#C2@a1">holds</a>' in page
    assert mx.map_markdown([], sets) == "" and mx.map_html([], sets) == ""


# --- onset per variant, stored and read back; the report without figures -----------------

TINY = """\
name: tiny
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.3 s, substeps: 10}
groups:
  ko@nominal: {vary: {controller.k_o: [500, 750]}}
  ko@soft: {set: {rig.specimen.K_s: "1 MN/m"}, vary: {controller.k_o: [500, 750]}}
  ko@stiff: {set: {rig.specimen.K_s: "30 MN/m"}, vary: {controller.k_o: [500, 750]}}
"""


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_onset_per_variant_is_stored_read_back_and_reported(tmp_path):
    spec, out = tmp_path / "tiny.yaml", tmp_path / "r.h5"
    spec.write_text(TINY)
    assert _invoke("run", spec, "-o", out, "-j", "1").exit_code == 0
    res = _invoke("onset", spec, "-o", out)
    assert res.exit_code == 0, res.output
    got = store.read_onset(out)
    assert list(got) == ["@nominal", "@soft", "@stiff"]
    assert [r.group for r in got.values()] == ["ko@nominal", "ko@soft", "ko@stiff"]
    # the soft specimen overshoots at any gain (measured: onset <= 1 1/s), the others not
    assert got["@soft"].k_onset < 100 < got["@nominal"].k_onset
    assert got["@stiff"].k_onset != got["@nominal"].k_onset
    assert all(r.template_run_id for r in got.values())
    again = _invoke("onset", spec, "-o", out)
    assert again.output.count("stored result reused") == 3
    from ehbench.report.build import build_report

    s = build_report(out, tmp_path / "rep", figures=False)
    assert not list((tmp_path / "rep").glob("*.png"))
    md = (tmp_path / "rep" / "claims.md").read_text()
    assert "### K_s (rig.specimen.K_s)" in md
    k = {r: f"<= {o.k_hi:g}" if o.k_lo == 0 else f"{o.k_onset:.0f}" for r, o in got.items()}
    assert f"| k_onset [1/s] | {k['@soft']} | {k['@nominal']} | {k['@stiff']} |" in md
    assert any("figures not drawn" in n for n in s.notes)


def test_onset_refuses_a_variant_ko_group_varying_more(tmp_path):
    spec = tmp_path / "bad.yaml"
    old, new = "[500, 750]}}\n  ko@stiff", "[500], sim.delay: [0, 1]}}\n  ko@stiff"
    spec.write_text(TINY.replace(old, new))
    res = _invoke("onset", spec)
    assert res.exit_code == 2 and "group 'ko@soft' varies more than controller.k_o" in res.stderr
