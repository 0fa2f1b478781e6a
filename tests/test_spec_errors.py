"""Bad specs and overrides: one line on stderr that starts with the key path and says what was
expected, exit code 2, no traceback (typer's CliRunner on ``ehbench.cli.app``, and one case
through the installed console script)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.core.strict import SpecError

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "experiments" / "nominal.yaml"

# (overrides, the exact start of the message after "ehbench: error: ", a part of the rest)
OVERRIDES = [
    (["rig.actuator.V_bb=1"], "rig.actuator.V_bb: unknown key", "expected one of A_b"),
    (["foo=1"], "foo: unknown key", "expected one of name"),
    (["sim.substeps=2.5"], "sim.substeps: expected an integer", "got 2.5"),
    (["rig.valve.spool_dynamics=1"], "rig.valve.spool_dynamics: expected true or false", "1"),
    (["controller.k_o=[1, 2]"], "controller.k_o: expected a number or a quantity", "[1/s]"),
    (["rig.actuator.V_b=3 kg"], "rig.actuator.V_b: '3 kg' has units of kg", "[m^3]"),
    (["controller.model.C_L=1 MPa"], "controller.model.C_L: '1 MPa' has units", "m^3/(s*Pa)"),
    (["controller.k_o=fast"], "controller.k_o: cannot read 'fast' as a quantity", "[1/s]"),
    (["rig.actuator.V_b=-2 m^3"], "rig.actuator.V_b: -2.0 is not > 0", "[m^3]"),
    (["rig.actuator.V_b=10 cm^3"], "rig.actuator.V_b/V_t: chamber volume must stay > 0", ""),
    (["sim.Ts=0"], "sim.Ts: 0.0 is not > 0", "[s]"),
    (["sim.Ts=-1 ms"], "sim.Ts: -0.001 is not > 0", "[s]"),
    (["sim.delay=2"], "sim.delay: ", "is not <= 1"),
    (["sim.integrator=euler"], "sim.integrator: 'euler' is not one of", "rk4"),
    (["controller.kind=pidd"], "controller.kind: 'pidd' is not one of", "nlc"),
    (["reference.kind=ramp"], "reference.kind: 'ramp' is not one of", "pulse"),
    (["reference.kind=sine"], "reference.F0: unknown key", "expected one of offset"),
    (["reference.F1=0 N"], "reference.F1: 0.0 equals F0", "two levels"),
    (["rig.preset=papr"], "rig.preset: 'papr' is not one of", "paper, ideal"),
    (["rig.supply.p_R=30 MPa"], "rig.supply.p_R: 30000000.0 is not < p_S", "[Pa]"),
    (["rig.actuator=3"], "rig.actuator: expected a mapping of Actuator fields", "got 3"),
    (["sim.Ts.x=1"], "sim.Ts: is not a mapping, cannot set sim.Ts.x", ""),
    (["sim.Ts=[1"], "sim.Ts: cannot read value '[1'", ""),
    (["novalue"], "--set 'novalue': expected key.path=value", ""),
    (["=3"], "--set '=3': expected key.path=value", ""),
]


def _invoke(args: list[str]):
    return CliRunner().invoke(app, args)


def _assert_one_line_error(result, start: str, part: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    prefix = "ehbench: error: "
    assert lines[0].startswith(prefix + start), lines[0]
    assert part in lines[0][len(prefix) + len(start) :]
    assert "Traceback" not in result.output
    assert isinstance(result.exception, SystemExit)


@pytest.mark.parametrize(("sets", "start", "part"), OVERRIDES, ids=[o[0][0] for o in OVERRIDES])
def test_bad_override(sets, start, part):
    args = ["simulate", str(NOMINAL)]
    for s in sets:
        args += ["--set", s]
    _assert_one_line_error(_invoke(args), start, part)


def _spec_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


def _nominal_without(line_start: str) -> str:
    lines = NOMINAL.read_text().splitlines()
    kept = [ln for ln in lines if not ln.strip().startswith(line_start)]
    assert len(kept) == len(lines) - 1
    return "\n".join(kept) + "\n"


def test_missing_required_reference_field(tmp_path):
    path = _spec_file(tmp_path, _nominal_without("F1:"))
    _assert_one_line_error(_invoke(["simulate", str(path)]), "reference: missing key reference.F1",
                           "")  # fmt: skip


def test_bad_yaml(tmp_path):
    path = _spec_file(tmp_path, "rig:\n  preset: paper\n   bad: [1\n")
    _assert_one_line_error(_invoke(["simulate", str(path)]), f"{path}: line 3 is not valid YAML",
                           "")  # fmt: skip


def test_spec_that_is_not_a_mapping(tmp_path):
    path = _spec_file(tmp_path, "- 1\n- 2\n")
    _assert_one_line_error(_invoke(["simulate", str(path)]),
                           f"{path}: expected a mapping at the top level", "")  # fmt: skip


def test_section_that_is_not_a_mapping(tmp_path):
    path = _spec_file(tmp_path, NOMINAL.read_text().replace("rig:\n  preset: paper\n", "rig: 3\n"))
    _assert_one_line_error(_invoke(["simulate", str(path)]), "rig: expected a mapping", "got 3")


def test_missing_spec_file(tmp_path):
    path = tmp_path / "nope.yaml"
    _assert_one_line_error(_invoke(["simulate", str(path)]), f"{path}: no such spec file", "")


def test_bad_output_suffix(tmp_path):
    out = tmp_path / "run.txt"
    _assert_one_line_error(_invoke(["simulate", str(NOMINAL), "--out", str(out)]),
                           f"--out {out}: expected a .npz or .csv file", "")  # fmt: skip
    assert not out.exists()


def test_console_script_reports_a_bad_override():
    """Through a real process: the installed entry point, stderr one line, exit 2."""
    exe = Path(sys.executable).with_name("ehbench")
    cmd = [str(exe), "simulate", str(NOMINAL), "--set", "rig.actuator.V_bb=1"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert len(proc.stderr.splitlines()) == 1
    assert proc.stderr.startswith("ehbench: error: rig.actuator.V_bb: unknown key")
    assert "Traceback" not in proc.stderr


# --- size guard and unreadable specs (issue 16) ---------------------------------------------


def test_binary_and_hdf5_specs_and_directories(tmp_path):
    (tmp_path / "b.yaml").write_bytes(b"name: x\n\xff\xfe")
    (tmp_path / "r.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    (tmp_path / "d").mkdir()
    for name, rest, part in [
        ("b.yaml", ": is a binary file", "(byte 0xff at offset 8 is not UTF-8)"),
        ("r.h5", ": is an HDF5 file", "expected a YAML spec"),
        ("d", ": is a directory", "expected a YAML spec file"),
    ]:
        path = str(tmp_path / name)
        _assert_one_line_error(_invoke(["validate", path]), path + rest, part)


SIZED = [  # (groups, expected count): the raw count agrees with the expansion
    ("  g: {vary: {controller.k_o: [1, 2, 3], sim.substeps: [1, 2]}}\n", 6),
    ("  g: {mode: zip, vary: {controller.k_o: [1, 2, 3], sim.substeps: [1, 2, 3]}}\n", 3),
    ("  g: {mode: one_at_a_time, vary: {controller.k_o: [1, 2, 3], sim.substeps: [1, 2]}}\n", 5),
    ("  g: {vary: {controller.model.beta_e: {scale: [0.9, 1.1]}}}\n  h: {}\n", 3),
    ("  m: {kind: monte_carlo, n: 7, seed: 1, sample: "
     "{controller.k_o: {dist: uniform, low: 500, high: 1000}}}\n", 7),
    ("  s: {kind: sensitivity, method: sobol, n: 4, seed: 1, bounds: "
     "{controller.k_o: [500, 1000], sim.Ts: [1 ms, 2 ms]}}\n", 4 * (2 + 2)),
    ("  s: {kind: sensitivity, method: sobol, n: 4, seed: 1, second_order: true, bounds: "
     "{controller.k_o: [500, 1000], sim.Ts: [1 ms, 2 ms]}}\n", 4 * (2 * 2 + 2)),
    ("  s: {kind: sensitivity, method: morris, n: 3, seed: 1, bounds: "
     "{controller.k_o: [500, 1000], sim.Ts: [1 ms, 2 ms]}}\n", 3 * (2 + 1)),
]  # fmt: skip


@pytest.mark.parametrize(("groups", "n"), SIZED, ids=[f"n{n}" for _, n in SIZED])
def test_the_size_guard_counts_what_expansion_builds(tmp_path, groups, n):
    from ehbench.study.groups import check_size, expand
    from ehbench.study.spec import load_spec

    path = _spec_file(tmp_path, NOMINAL.read_text().split("groups:")[0] + "groups:\n" + groups)
    spec = load_spec(path)
    assert check_size(spec) == n == len(expand(spec))
    tight = load_spec(path, max_cases=n - 1)
    with pytest.raises(SpecError, match=rf"^groups: expand to {n} cases, more than the limit "
                       rf"of {n - 1} \("):  # fmt: skip
        expand(tight)
    assert len(expand(load_spec(path, max_cases=n))) == n  # at the limit: allowed


def test_max_cases_on_the_command_line(tmp_path):
    big = ", ".join(["1"] * 1001)
    text = NOMINAL.read_text().split("groups:")[0]
    path = _spec_file(tmp_path, text + f"groups:\n  g:\n    vary:\n      controller.k_o: [{big}]\n"
                      f"      sim.substeps: [{big}]\n")  # fmt: skip
    t0 = time.perf_counter()
    res = _invoke(["validate", str(path)])
    assert time.perf_counter() - t0 < 10.0  # refused before 1e6 cases are built
    _assert_one_line_error(res, "groups: expand to 1002001 cases, more than the limit of "
                           "1000000", "--max-cases N raises the limit")  # fmt: skip
    res = _invoke(["validate", str(path), "--max-cases", "1000"])
    _assert_one_line_error(res, "groups: expand to 1002001 cases, more than the limit of 1000 ",
                           "")  # fmt: skip
