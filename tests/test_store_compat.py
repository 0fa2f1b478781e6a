"""Results files written before the store was split into modules stay readable: the smoke
file of ``tests/data`` (written by the code of commit 97c1c2f, before run verdicts) opens
with the reading API, its metrics are bitwise those recorded then, its verdicts are derived
from the status ("n/a" for its ok runs), reruns on it (skipped, then forced) keep the
metrics, and reading a results file never loads numba."""

from __future__ import annotations

import json
import math
import os
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np

from ehbench import store

DATA = Path(__file__).resolve().parent / "data"
OLD = DATA / "smoke-v1.h5"
EXPECTED = json.loads((DATA / "smoke-v1.metrics.json").read_text())
ROOT = DATA.parents[1]


def _bits(v: float | None) -> bytes | None:
    return None if v is None else struct.pack("<d", v)


def _with_verdict(e: dict, verdict: str) -> dict:
    """An expected record with "verdict" after "status", as RunRecord.to_json orders it."""
    out = {}
    for k, v in e.items():
        out[k] = v
        if k == "status":
            out["verdict"] = verdict
    return out


def _assert_same_metrics(records: list[store.RunRecord], verdict: str = store.NO_VERDICT) -> None:
    got = [r.to_json() for r in records]
    assert [g["run_id"] for g in got] == [e["run_id"] for e in EXPECTED]
    for g, e in zip(got, EXPECTED, strict=True):
        assert {k: v for k, v in g.items() if k != "metrics"} == {
            k: v for k, v in _with_verdict(e, verdict).items() if k != "metrics"
        }
        assert list(g["metrics"]) == list(e["metrics"])
        assert {k: _bits(v) for k, v in g["metrics"].items()} == {
            k: _bits(v) for k, v in e["metrics"].items()
        }


def test_the_old_file_reads_with_bitwise_equal_metrics():
    records = store.read_table(OLD)
    _assert_same_metrics(records)
    expected = [_with_verdict(e, "n/a") for e in EXPECTED]  # the old text, verdicts added
    assert store.metrics_json(records) == json.dumps(expected, indent=2)
    assert store.studies(OLD) == ["ko", "beta_e"]
    assert store.status_counts(records) == {"ok": 5, "unstable": 0, "error": 0}
    assert store.verdict_counts(records) == {
        "ok": 0, "limit_cycle": 0, "saturated": 0, "unstable": 0, "error": 0, "n/a": 5
    }  # fmt: skip


def test_the_old_file_has_no_verdict_column_and_derives_verdicts_from_the_status():
    import h5py

    with h5py.File(OLD, "r") as f:  # the layout of the old file, as plain h5py sees it
        assert "verdict" not in f["metrics"].dtype.names
        assert "verdict" not in f["runs"][EXPECTED[0]["run_id"]].attrs
    assert store.read_run(OLD, EXPECTED[0]["run_id"])["verdict"] == "n/a"
    assert [store.derived_verdict(s) for s in ("ok", "unstable: end stop", "error")] == [
        "n/a", "unstable", "error"
    ]  # fmt: skip


def test_the_old_file_has_its_provenance_case_run_and_traces():
    prov = store.provenance(OLD)
    assert prov["format"] == store.FORMAT and prov["format_version"] == 1  # as written then
    assert prov["spec_name"] == "smoke" and prov["metric_keys"] == list(EXPECTED[0]["metrics"])
    assert len(prov["sessions"]) == 1 and prov["sessions"][0]["started"].endswith("+0000")
    rid = EXPECTED[0]["run_id"]
    case = store.read_case(OLD, rid)
    assert case["controller"]["k_o"] == 500.0
    run = store.read_run(OLD, rid)
    assert run["status"] == "ok" and run["traces"]["channels"] == list(store.CORE_CHANNELS)
    traj = store.read_trajectory(OLD, rid)
    assert list(traj) == ["t", *store.CORE_CHANNELS]
    assert traj["t"].shape == traj["F"].shape and np.all(np.isfinite(traj["F"]))
    assert math.isclose(traj["t"][1] - traj["t"][0], run["Ts"])
    info = store.inspect_output(OLD)
    assert info is not None and set(info["runs"]) == {e["run_id"] for e in EXPECTED}


#: metrics whose definition changed since the old file was written (docs/metrics.md): their
#: old values are not expected back from today's code
REDEFINED: frozenset[str] = frozenset(
    k + s for k in ("overshoot_pct", "settling_time_s", "chatter_rate_hz") for s in ("", "_down")
)


def _by_label(records: list[store.RunRecord]) -> dict[tuple[str, str], dict[str, float]]:
    return {(r.study, r.label): r.metrics for r in records}


#: The rig physics the old file was run with, selected from the spec: issue 14 made LuGre
#: friction, the 9.39 MN/m pad and its loss factor the preset's default; the former model
#: is still there and must give the old numbers bit for bit.
PRE_ISSUE_14_PHYSICS = (
    "rig.friction.model=tanh",
    "rig.friction.F_s=30 N",
    "rig.friction.v_s=10 mm/s",
    "rig.specimen.K_s=5 MN/m",
    "rig.specimen.c_s=1000 N*s/m",
    "rig.specimen.eta=0",
)


def test_todays_code_reproduces_the_old_files_metrics_bitwise(tmp_path):
    """Running the old file's spec again over it: cases whose schema gained fields since get
    new run ids and run again; every metric the old file holds comes back bit for bit."""
    from ehbench.study.runner import RunOptions, run_study
    from ehbench.study.spec import load_spec

    out = tmp_path / "smoke.h5"
    shutil.copyfile(OLD, out)
    spec = load_spec(ROOT / "experiments" / "smoke.yaml", PRE_ISSUE_14_PHYSICS)
    summary = run_study(spec, out, RunOptions(n_jobs=1))
    assert summary.n_run + summary.n_skipped == 5
    old, new = _by_label(store.read_table(OLD)), _by_label(store.read_table(out))
    assert old.keys() == new.keys()
    for key, metrics in old.items():
        same = {k: _bits(v) for k, v in metrics.items() if k not in REDEFINED}
        assert same == {k: _bits(new[key][k]) for k in same}, key
    summary = run_study(spec, out, RunOptions(n_jobs=1, force=True))  # the runs again, anew
    assert summary.n_run == 5
    (session,) = store.provenance(out)["sessions"]  # --force starts the file anew
    assert session["started"].endswith("Z") and session["finished"].endswith("Z")  # UTC now


_NO_NUMBA = """
import sys, types
stub = types.ModuleType("ehbench.core.numba_cache")  # the package's numba cache set-up
stub.configure = lambda: None
sys.modules["ehbench.core.numba_cache"] = stub
import ehbench.store
ehbench.store.read_table(sys.argv[1])
ehbench.store.read_trajectory(sys.argv[1], sys.argv[2])
ehbench.store.provenance(sys.argv[1])
bad = [m for m in ("numba", "ehbench.sim.simulate", "ehbench.study.spec") if m in sys.modules]
print(" ".join(bad))
"""


def test_reading_a_results_file_never_loads_numba():
    """The store's own imports (ehbench/__init__ configures the numba cache; that set-up is
    replaced here, so the test sees what the store itself loads)."""
    out = subprocess.run(
        [sys.executable, "-c", _NO_NUMBA, str(OLD), EXPECTED[0]["run_id"]],
        capture_output=True, text=True, check=True, cwd=ROOT,
    )  # fmt: skip
    assert out.stdout.strip() == ""


def test_importing_the_package_and_reading_never_loads_numba():
    code = _NO_NUMBA.split("import ehbench.store", 1)[1]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(ROOT / ".numba_cache")}  # as a fresh shell has it
    out = subprocess.run(
        [sys.executable, "-c", "import sys\nimport ehbench.store" + code, str(OLD),
         EXPECTED[0]["run_id"]],
        capture_output=True, text=True, check=True, cwd=ROOT, env=env,
    )  # fmt: skip
    assert out.stdout.strip() == ""
