"""`ehbench validate | run | metrics | show` (typer's CliRunner), and real processes: SIGKILL in
the middle of a study then a rerun, Ctrl-C on -j2, and a second run refused by the lock."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.sim.evaluate import evaluate as real_evaluate
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import Journal, lock, pending_runs, read_run, read_table
from ehbench.store.runs import stored_ids
from ehbench.study import runner
from ehbench.study.groups import expand, unique_cases
from ehbench.study.spec import load_spec

EXE = Path(sys.executable).with_name("ehbench")

SPEC = """\
name: {name}
rig: {{preset: paper}}
controller:
  kind: nlc
  k_o: 750 1/s
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}}
sim: {{Ts: 1 ms, duration: 0.3 s, substeps: {substeps}}}
groups:
  ko:
    vary: {{controller.k_o: {ko}}}
  beta:
    vary: {{controller.model.beta_e: {{scale: [0.8, 1.0]}}}}
"""


def _spec(tmp_path: Path, name="t", ko="[500, 750]", substeps=10) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(SPEC.format(name=name, ko=ko, substeps=substeps))
    return path


def _invoke(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


def _one_line_error(result, start: str) -> str:
    assert result.exit_code == 2, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("ehbench: error: " + start), result.stderr
    assert "Traceback" not in result.output
    return lines[0]


def test_validate_prints_the_count_and_a_table(tmp_path):
    r = _invoke("validate", _spec(tmp_path))
    assert r.exit_code == 0, r.output
    assert "t: 4 cases in 2 studies, 3 unique runs" in r.stdout
    for label in ("ko: k_o=500", "ko: k_o=750", "beta: beta_e=x0.8", "beta: beta_e=x1"):
        assert label in r.stdout
    r = _invoke("validate", _spec(tmp_path), "--set", "groups.ko.vary.controller.k_o=[]")
    _one_line_error(r, "groups.ko.vary.controller.k_o: is an empty list")


def test_validate_cites_the_line(tmp_path):
    path = _spec(tmp_path, ko="[500, -1]")
    line = _one_line_error(_invoke("validate", path), "groups.ko.vary.controller.k_o[1]: ")
    assert line.endswith("(line 10)")


def test_run_metrics_and_show(tmp_path):
    out = tmp_path / "r.h5"
    r = _invoke("run", _spec(tmp_path), "-o", out, "-j", "1")
    assert r.exit_code == 0, r.output
    assert "ran 3 (ok 3, unstable 0, error 0)" in r.stderr
    data = json.loads(_invoke("metrics", out, "--json").stdout)
    assert len(data) == 4
    assert {"run_id", "study", "controller", "params", "status", "metrics"} <= set(data[0])
    assert data[0]["params"] == {"controller.k_o": 500.0} and data[0]["controller"] == "nlc"
    assert list(data[0]["metrics"]) == list(ALL_METRIC_KEYS)
    assert data[2]["params"] == {"controller.model.beta_e": 0.8 * 850e6}
    beta = json.loads(_invoke("metrics", out, "--json", "--study", "beta").stdout)
    assert [d["study"] for d in beta] == ["beta", "beta"]
    csv = _invoke("metrics", out, "--csv").stdout.splitlines()
    assert len(csv) == 5 and csv[0].startswith("study,label,run_id,controller,status")
    md = _invoke("metrics", out, "--md").stdout
    assert "### ko" in md and "| beta: beta_e=x0.8 | ok |" in md
    assert "ko: k_o=500" in _invoke("metrics", out).stdout
    shown = _invoke("show", out)
    assert shown.exit_code == 0
    for part in (
        "runs: 3 of 3 stored (4 of 4 listed cases); ok 3, unstable 0, error 0",
        "spec 't'",
        "ehbench 0.1.0",
        "numba",
        "sessions: 1",
    ):
        assert part in shown.stdout, part
    r = _invoke("run", _spec(tmp_path), "-o", out)  # nothing to do
    assert r.exit_code == 0 and "skipped 3 up to date" in r.stderr


def test_run_show_and_metrics_count_and_show_verdicts(tmp_path):
    """k_o = 2000 limit-cycles on this spec's hold (tests/test_runner.py checks it against
    run_verdict); every output names or counts its verdict."""
    out = tmp_path / "r.h5"
    r = _invoke("run", _spec(tmp_path, ko="[500, 2000]"), "-o", out, "-j", "1")
    assert r.exit_code == 0, r.output
    assert "ran 4 (ok 4, unstable 0, error 0)" in r.stderr  # the status line as before
    verdicts = "verdicts: ok 3, limit_cycle 1, saturated 0, unstable 0, error 0"
    assert verdicts in r.stderr
    data = json.loads(_invoke("metrics", out, "--json").stdout)
    assert [(d["label"], d["status"], d["verdict"]) for d in data] == [
        ("ko: k_o=500", "ok", "ok"),
        ("ko: k_o=2000", "ok", "limit_cycle"),
        ("beta: beta_e=x0.8", "ok", "ok"),
        ("beta: beta_e=x1", "ok", "ok"),
    ]
    csv = _invoke("metrics", out, "--csv").stdout.splitlines()
    assert csv[0].startswith("study,label,run_id,controller,status,verdict,")
    assert csv[2].split(",")[4:6] == ["ok", "limit_cycle"]
    assert "| ko: k_o=2000 | ok | limit_cycle |" in _invoke("metrics", out, "--md").stdout
    table = _invoke("metrics", out).stdout
    assert "verdict" in table and "limit_cycle" in table
    shown = _invoke("show", out).stdout
    assert "runs: 4 of 4 stored (4 of 4 listed cases); ok 4, unstable 0, error 0" in shown
    assert verdicts in shown and "limit_cycle 1" in shown.split("studies")[1]  # per study
    r = _invoke("run", _spec(tmp_path, ko="[500, 2000]"), "-o", out)  # nothing ran: no line
    assert r.exit_code == 0 and "verdicts:" not in r.stderr


def test_metrics_usage_errors(tmp_path):
    _one_line_error(_invoke("metrics", tmp_path / "none.h5"), f"{tmp_path / 'none.h5'}: no such")
    out = tmp_path / "r.h5"
    _invoke("run", _spec(tmp_path), "-o", out, "-j", "1")
    _one_line_error(_invoke("metrics", out, "--json", "--csv"), "--json and --csv: choose one")
    _one_line_error(_invoke("metrics", out, "--study", "nope"), "--study nope: not in the file")
    _one_line_error(
        _invoke("run", _spec(tmp_path), "-o", out, "--traces", "some"),
        "--traces: 'some' is not one of full, decimated, none",
    )


def test_run_exits_1_when_a_case_errors(tmp_path, monkeypatch):
    spec = _spec(tmp_path)
    bad = expand(load_spec(spec))[0].run_id

    def fake(case):
        if case.run_id() == bad:
            raise ZeroDivisionError("no")
        return real_evaluate(case)

    monkeypatch.setattr(runner, "evaluate", fake)
    r = _invoke("run", spec, "-o", tmp_path / "r.h5", "-j", "1")
    assert r.exit_code == 1, r.output
    assert f"error {bad} ko: k_o=500: ZeroDivisionError: no" in r.stderr
    assert "ran 3 (ok 2, unstable 0, error 1)" in r.stderr


def test_run_refuses_a_locked_output_and_another_spec(tmp_path):
    out = tmp_path / "r.h5"
    with lock(out):
        line = _one_line_error(_invoke("run", _spec(tmp_path), "-o", out), f"{out}: in use")
        assert f"pid {os.getpid()}" in line
    assert not out.exists()
    assert _invoke("run", _spec(tmp_path), "-o", out, "-j", "1").exit_code == 0
    _one_line_error(
        _invoke("run", _spec(tmp_path, name="u"), "-o", out),
        f"{out}: made from spec 't', not 'u'; use --force",
    )
    assert _invoke("run", _spec(tmp_path, name="u"), "-o", out, "--force").exit_code == 0


# --- real processes -----------------------------------------------------------------------

SLOW_KO = "[300, 400, 500, 600, 650, 700, 750, 800, 850, 900, 950, 1000]"


def _slow(tmp_path: Path, substeps: int = 1000) -> Path:
    """14 listed, 13 unique cases of about 0.1 s each at 1000 RK4 substeps per sample."""
    return _spec(tmp_path, name="slow", ko=SLOW_KO, substeps=substeps)


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [str(EXE), *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _done(out: Path) -> int:
    """Runs finished so far: committed plus waiting in the journal."""
    stored = set()
    if out.exists():
        stored = {r.run_id for r in read_table(out)}
    return len(stored) + pending_runs(out)


def _wait_for(proc: subprocess.Popen, cond, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, f"finished early: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.01)


def _check_consistent(out: Path, listed: dict[str, str]) -> int:
    """A file left by a killed run: readable, each run once, listing consistent."""
    if not out.exists():
        return 0
    records = read_table(out)
    with h5py.File(out, "r") as f:
        runs = sorted(stored_ids(f))
        table = [r.decode() for r in f["metrics"]["run_id"]]
    assert len(table) == len(set(table)) == len(runs) and sorted(table) == runs
    assert {r.run_id for r in records} == set(runs) and set(runs) <= set(listed)
    assert all(listed[r.run_id] for r in records)
    return len(runs)


def _metrics(out: Path) -> dict[str, np.ndarray]:
    return {r.run_id: np.array(list(r.metrics.values())) for r in read_table(out)}


def test_sigkill_mid_study_then_rerun_completes_it(tmp_path):
    spec = _slow(tmp_path)
    cases = expand(load_spec(spec))
    listed = {c.run_id: c.label for c in cases}
    n_unique = len(unique_cases(cases))
    ref = tmp_path / "ref.h5"
    done = subprocess.run(
        [str(EXE), "run", spec, "-o", ref, "-j", "2"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    out = tmp_path / "out.h5"
    args = ("run", spec, "-o", out, "-j", "1", "--chunk", "1", "--commit-every", "0")
    seen = []
    for target in (2, 7):  # kill early, then again later in the resumed run
        proc = _start(*args)
        _wait_for(proc, lambda target=target: _done(out) >= target)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=60)
        assert proc.returncode == -signal.SIGKILL
        seen.append(_check_consistent(out, listed))
    assert seen[-1] >= 2 or pending_runs(out) >= 2
    final = subprocess.run(
        [str(EXE), *map(str, args)], capture_output=True, text=True, timeout=300, check=False
    )
    assert final.returncode == 0, final.stderr
    assert _check_consistent(out, listed) == n_unique
    assert not Journal.path_for(out).exists()
    assert [(r.study, r.label, r.run_id) for r in read_table(out)] == [
        (r.study, r.label, r.run_id) for r in read_table(ref)
    ]
    a, b = _metrics(out), _metrics(ref)
    assert a.keys() == b.keys()
    assert all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)  # bitwise


def test_ctrl_c_on_two_workers_keeps_what_finished(tmp_path):
    spec = _slow(tmp_path)
    out = tmp_path / "out.h5"
    proc = _start("run", spec, "-o", out, "-j", "2", "--chunk", "1")
    _wait_for(proc, lambda: pending_runs(out) >= 3)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends to the foreground group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    kept = len({r.run_id for r in read_table(out)})
    assert kept >= 3 and not Journal.path_for(out).exists()
    again = subprocess.run(
        [str(EXE), "run", spec, "-o", out, "-j", "1"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert again.returncode == 0, again.stderr
    assert f"skipped {kept} up to date" in again.stderr


def test_a_second_run_on_the_same_output_is_refused(tmp_path):
    spec = _slow(tmp_path, substeps=4000)  # long enough for a second process to start
    out = tmp_path / "out.h5"
    first = _start("run", spec, "-o", out, "-j", "1", "--chunk", "1")
    _wait_for(first, lambda: pending_runs(out) >= 1)
    second = subprocess.run(
        [str(EXE), "run", spec, "-o", out], capture_output=True, text=True, timeout=120, check=False
    )
    assert second.returncode == 2
    assert second.stderr.startswith(
        f"ehbench: error: {out}: in use by another ehbench run (pid {first.pid} on "
    )
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    n_unique = len(unique_cases(expand(load_spec(spec))))
    assert len({r.run_id for r in read_table(out)}) == n_unique


@pytest.mark.parametrize("flag", ["--float32", "--traces=decimated", "--traces=none"])
def test_trace_options_reach_the_file(tmp_path, flag):
    out = tmp_path / "r.h5"
    assert _invoke("run", _spec(tmp_path), "-o", out, "-j", "1", flag).exit_code == 0
    rid = read_table(out)[0].run_id
    info = read_run(out, rid)
    with h5py.File(out, "r") as f:
        if flag == "--traces=none":
            assert len(f["traces"]) == 0 and info["traces"] is None
        else:
            (d,) = f["traces"].values()
            assert d.dtype == (np.float32 if flag == "--float32" else np.float64)
            assert info["traces"]["step"] == (5 if "decimated" in flag else 1)


REFERENCE_SPEC = """\
name: ref
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.3 s, integrator: reference}
groups:
  ko:
    vary: {controller.k_o: [600, 750]}
"""


def test_the_reference_integrator_gives_the_same_bits_on_one_and_two_jobs(tmp_path):
    """scipy's Radau (LAPACK) gives other last bits in a process whose BLAS started with
    several threads, even limited to one at run time; the command sets one thread before
    numpy is imported, as the workers have: -j 1 and -j 2 agree bit for bit (they differed
    in 25 metrics of these two runs before)."""
    spec = tmp_path / "ref.yaml"
    spec.write_text(REFERENCE_SPEC)
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1])
    outs = []
    for jobs in (1, 2):
        out = tmp_path / f"j{jobs}.h5"
        cmd = [sys.executable, "-m", "ehbench", "run", str(spec), "-o", str(out),
               "-j", str(jobs), "-q"]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        outs.append({r.run_id: np.array(list(r.metrics.values())) for r in read_table(out)})
    assert outs[0].keys() == outs[1].keys() and len(outs[0]) == 2
    assert all(np.array_equal(outs[0][k], outs[1][k], equal_nan=True) for k in outs[0])
