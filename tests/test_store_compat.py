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

import h5py
import numpy as np
import pytest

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


# --- format 1 as written just before format 2 (tests/data/make_store_v1.py) ---------------

V1_FILES = ("store-v1-lz4.h5", "store-v1-zlib.h5")
V1_EXPECTED = json.loads((DATA / "store-v1.expected.json").read_text())
SMOKE_SHORT = ["sim.duration=0.3"]  # the spec the fixtures were run from


def _hex(v: float) -> str:
    return struct.pack("<d", v).hex()


def _digest(a: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest() + f":{a.dtype}:{a.shape}"


def _as_written(run: dict) -> dict:
    return {**run, "metrics": {k: _hex(v) for k, v in run["metrics"].items()}}


def _check_runs(path: Path, expected: dict, skip: frozenset[str] = frozenset()) -> None:
    """Every run of ``expected`` (but ``skip``) reads back from ``path`` as format 1's code
    read it: record (metrics bit for bit), case, and every trace channel's bytes."""
    for rid, want in expected["runs"].items():
        if rid in skip:
            continue
        assert _as_written(store.read_run(path, rid)) == want["run"], rid
        assert store.read_case(path, rid) == want["case"], rid
        if "traces" in want:
            got = store.read_trajectory(path, rid)
            assert {k: _digest(v) for k, v in got.items()} == want["traces"], rid
        else:
            with pytest.raises(store.ResultsError, match="stored without traces"):
                store.read_trajectory(path, rid)


@pytest.mark.parametrize("name", V1_FILES)
def test_a_format_1_file_reads_as_format_1_code_read_it(name):
    path, want = DATA / name, V1_EXPECTED[name]
    with h5py.File(path, "r") as f:  # what the fixture is: groups per run
        assert f.attrs["format_version"] == 1 and "runs" in f and "run_info" not in f
    got = []
    for r in store.read_table(path):
        d = r.to_json()
        d["metrics"] = {k: _hex(v) for k, v in r.metrics.items()}
        got.append(d)
    assert got == want["table"]
    assert [r.run_id for r in store.stale_runs(path)] == want["stale"]
    info = store.inspect_output(path)
    assert info is not None
    got_info = {k: ([list(x) for x in info[k]] if k == "index" else info[k]) for k in info}
    assert {k: got_info[k] for k in want["inspect"]} == want["inspect"]
    _check_runs(path, want)
    assert any(w["run"]["status"] == "error" for w in want["runs"].values()) == (
        "lz4" in name
    )  # the lz4 fixture holds an error run and a stale one


def _listings_of(path: Path) -> list[store.Listing]:
    """The listings of a stored file's /index, with each run's stored case."""
    with h5py.File(path, "r") as f:
        rows = f["index"][()]
    return [
        store.Listing(r["study"].decode(), int(r["position"]), r["label"].decode(),
                      r["run_id"].decode(), r["controller"].decode(), json.loads(r["params"]),
                      json.loads(r["given"]),
                      json.dumps(store.read_case(path, r["run_id"].decode())))
        for r in rows
    ]  # fmt: skip


@pytest.mark.parametrize("name", V1_FILES)
def test_a_format_1_file_kept_is_migrated_to_format_2_at_its_next_commit(tmp_path, name):
    """A commit that keeps the runs of a format-1 file writes format 2: no group per run,
    every run (the stale one too) read back as before, its session kept."""
    out = tmp_path / name
    shutil.copyfile(DATA / name, out)
    want = V1_EXPECTED[name]
    keep = frozenset(want["runs"])
    prov = store.provenance(out)
    with h5py.File(out, "r") as f:
        root = dict(f.attrs)  # as stored: JSON text
    n = store.commit(out, _listings_of(out), None, keep, root, prov["sessions"])
    assert n == len(want["table"])
    with h5py.File(out, "r") as f:
        assert f.attrs["format_version"] == 2 and "runs" not in f
        assert sorted(f["run_info"]["run_id"].astype(str)) == sorted(want["runs"])
    _check_runs(out, want)
    assert [r.run_id for r in store.stale_runs(out)] == want["stale"]
    before = out.read_bytes()
    store.commit(out, _listings_of(out), None, keep, root, prov["sessions"])  # v2 to v2
    _check_runs(out, want)
    assert abs(len(out.read_bytes()) - len(before)) < 8192  # no growth from a plain recommit


def test_resuming_a_format_1_file_retries_its_error_run_and_keeps_the_rest(tmp_path):
    """``ehbench run`` over the lz4 fixture: the error run is retried (now it runs), the
    other runs are skipped and read back bit for bit from the migrated file."""
    from ehbench.study.runner import RunOptions, run_study
    from ehbench.study.spec import load_spec

    name = "store-v1-lz4.h5"
    out = tmp_path / name
    shutil.copyfile(DATA / name, out)
    want = V1_EXPECTED[name]
    (bad,) = [rid for rid, w in want["runs"].items() if w["run"]["status"] == "error"]
    spec = load_spec(ROOT / "experiments" / "smoke.yaml", SMOKE_SHORT)
    s = run_study(spec, out, RunOptions(n_jobs=1))
    assert (s.n_run, s.n_skipped) == (1, 4)
    assert store.provenance(out)["format_version"] == 2
    _check_runs(out, want, skip=frozenset({bad}))
    assert store.read_run(out, bad)["status"] == "ok" and store.read_trajectory(out, bad)
    assert store.stale_runs(out) == []  # the full spec lists the stale run again


def test_a_format_1_file_salvages_into_format_2(tmp_path):
    name = "store-v1-lz4.h5"
    report = store.salvage(DATA / name, tmp_path / "s.h5")
    want = V1_EXPECTED[name]
    assert sorted(report.recovered) == sorted(want["runs"]) and report.lost == ()
    out = tmp_path / "s.h5"
    assert store.provenance(out)["format_version"] == 2
    salvaged = {rid: {**w, "run": {**w["run"], "session": 2}} for rid, w in want["runs"].items()}
    _check_runs(out, {"runs": salvaged})
