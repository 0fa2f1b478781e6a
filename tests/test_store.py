"""The results store (ehbench.store): traces written as compressed chunks read back bitwise by
plain h5py, the journal's torn-tail recovery, the atomic commit, the lock, the reading API."""

from __future__ import annotations

import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.sim.simulate import CHANNELS, simulate
from ehbench.store import (
    ALL_CHANNELS,
    CORE_CHANNELS,
    DECIMATION,
    Journal,
    LockedError,
    ResultsError,
    TraceOptions,
    commit,
    lock,
    make_listing,
    metrics_csv,
    metrics_json,
    metrics_md,
    open_results,
    pending_runs,
    provenance,
    read_case,
    read_run,
    read_table,
    read_trajectory,
    stale_runs,
    status_counts,
)
from ehbench.store.runs import stored_ids
from ehbench.study.groups import expand
from ehbench.study.runner import run_case
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "experiments" / "smoke.yaml"


def _listing(c):
    """The store's listing of a study case, from plain values; the old form agrees."""
    item = make_listing(
        c.study, c.position, c.label, c.run_id, c.controller, c.params, c.given, c.case.to_dict()
    )
    assert c.listing() == item  # the study's own listing is the store's
    return item


@pytest.fixture(scope="module")
def smoke():
    """(spec, listed cases) of the smoke study, shortened."""
    spec = load_spec(SMOKE, ["sim.duration=0.3"])
    return spec, expand(spec)


def _root(spec):
    return {
        "format": "ehbench-results",
        "format_version": 1,
        "spec_name": spec.name,
        "spec_text": spec.text,
        "spec_sha256": "x",
        "n_listed": 0,
        "n_unique": 0,
        "packages": "{}",
        "started": "s",
        "finished": "f",
    }


def _write(tmp_path, spec, cases, opts=None, results=None, name="r.h5"):
    out = tmp_path / name
    opts = opts or TraceOptions()
    journal = Journal.create(out, {"spec_name": spec.name})
    for c in cases:
        journal.append(results[c.run_id] if results else run_case(c.run_id, c.case, opts))
    n = commit(out, [_listing(c) for c in cases], journal, frozenset(), _root(spec), [{"s": 1}])
    journal.remove()
    return out, n


@pytest.mark.parametrize(
    "opts",
    [
        TraceOptions(),
        TraceOptions(channels="all"),
        TraceOptions(float32=True),
        TraceOptions(mode="decimated"),
    ],
    ids=["core", "all", "float32", "decimated"],
)
def test_traces_round_trip_bitwise(tmp_path, smoke, opts):
    spec, cases = smoke
    out, n = _write(tmp_path, spec, cases[:2], opts)
    assert n == 2
    c = cases[0]
    traj = simulate(c.case)
    got = read_trajectory(out, c.run_id)
    step = DECIMATION if opts.mode == "decimated" else 1
    names = ALL_CHANNELS if opts.channels == "all" else CORE_CHANNELS
    assert list(got) == ["t", *names]
    assert np.array_equal(got["t"], traj["t"][::step])  # t = k Ts rebuilt exactly
    dtype = np.float32 if opts.float32 else np.float64
    for name in names:
        assert got[name].dtype == dtype
        assert np.array_equal(got[name], traj[name][::step].astype(dtype)), name


@pytest.mark.parametrize("codec", ["lz4", "zlib"])
def test_traces_are_chunked_and_compressed_for_plain_h5py(tmp_path, smoke, codec):
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:1], TraceOptions(codec=codec))
    if codec == "lz4":
        import hdf5plugin  # noqa: F401 - plain h5py reads Blosc after this import
    with h5py.File(out, "r") as f:
        (row,) = f["run_info"][()]
        assert row["run_id"].decode() == cases[0].run_id and row["start"] == 0
        assert list(f["traces"]) == [row["traces"].decode()]  # one dataset per layout
        d = f["traces"][row["traces"].decode()]
        filters = d.id.get_create_plist()
        ids = [filters.get_filter(j)[0] for j in range(filters.get_nfilters())]
        assert ids == ([32001] if codec == "lz4" else [h5py.h5z.FILTER_SHUFFLE, 1])
        assert d.chunks is not None
        assert json.loads(d.attrs["channels"]) == list(CORE_CHANNELS)
        raw = d.shape[0] * d.shape[1] * d.dtype.itemsize
        assert d.id.get_storage_size() < 0.9 * raw  # compressed
        traj = simulate(cases[0].case)
        assert np.array_equal(d[CORE_CHANNELS.index("F")], traj["F"])
        assert f.attrs["format"] == "ehbench-results"
        assert d.attrs["codec"] == codec and d.maxshape == (len(CORE_CHANNELS), None)
        assert "runs" not in f  # no HDF5 object per run


#: the recipe of docs/results-format.md ("Reading without ehbench"), line for line, with
#: the run id and file from the command line and a print of what it read
PLAIN_READER = """
import json, sys
import h5py{plugin}
import numpy as np

with h5py.File(sys.argv[1], "r") as f:
    keys = json.loads(f.attrs["metric_keys"])
    table = f["metrics"][()]                         # every run's metrics: one read
    runs = f["run_info"][()]                         # where every run is: one read
    row = runs[runs["run_id"] == sys.argv[2].encode()][0]
    at, n = row["case_at"], row["case_len"]
    case = json.loads(f["text"][at : at + n].tobytes())        # the case, SI
    d = f["traces"][row["traces"].decode()]          # the run's trace layout
    rows = json.loads(d.attrs["channels"])
    start, n_stored = row["start"], row["n_stored"]
    F = d[rows.index("F"), start : start + n_stored]            # pressure force [N]
    t = np.arange(n_stored) * row["step"] * row["Ts"]          # time [s]
    print(json.dumps([d.attrs["codec"], len(t), float(F.sum()), case["label"],
                      "ehbench" in sys.modules, "numba" in sys.modules]))
"""


@pytest.mark.parametrize("codec", ["lz4", "zlib"])
def test_a_trace_reads_with_plain_h5py_as_documented(tmp_path, smoke, codec):
    """The reader of docs/results-format.md ("Reading without ehbench") in a fresh process
    that imports h5py (and hdf5plugin for lz4) only; zlib needs no plugin at all, and lz4
    without hdf5plugin fails (the negative control: the plugin is what makes it read)."""
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:1], TraceOptions(codec=codec))
    rid = cases[0].run_id
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "HDF5_PLUGIN_PATH")}
    script = tmp_path / "reader.py"
    script.write_text(PLAIN_READER.format(plugin="\nimport hdf5plugin" if codec == "lz4" else ""))
    done = subprocess.run([sys.executable, str(script), str(out), rid], capture_output=True,
                          text=True, env=env, cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    got_codec, n, total, label, had_ehbench, had_numba = json.loads(done.stdout)
    traj = simulate(cases[0].case)
    assert (got_codec, n, had_ehbench, had_numba) == (codec, traj["F"].shape[0], False, False)
    assert label == cases[0].label
    assert total == float(traj["F"].sum())
    if codec == "lz4":  # without the plugin, plain h5py cannot decompress the chunks
        script.write_text(PLAIN_READER.format(plugin=""))
        bad = subprocess.run([sys.executable, str(script), str(out), rid], capture_output=True,
                             text=True, env=env, cwd=tmp_path)  # fmt: skip
        assert bad.returncode != 0 and "OSError" in bad.stderr


def test_long_traces_span_several_chunks(tmp_path):
    long = load_spec(SMOKE, ["sim.duration=9", "sim.substeps=1"])
    c = expand(long)[0]
    out, _ = _write(tmp_path, long, [c])
    with h5py.File(out, "r") as f:
        (row,) = f["run_info"][()]
        d = f["traces"][row["traces"].decode()]
        assert row["n_stored"] == 9001 and d.id.get_num_chunks() == 2
        assert d.shape[1] == 2 * d.chunks[1] == 2 * 8192  # the last chunk padded
    assert np.array_equal(read_trajectory(out, c.run_id)["x_p"], simulate(c.case)["x_p"])


def test_metrics_status_and_case_are_stored(tmp_path, smoke):
    spec, cases = smoke
    results = {c.run_id: run_case(c.run_id, c.case, TraceOptions()) for c in cases}
    out, n = _write(tmp_path, spec, cases, results=results)
    records = read_table(out)
    assert [(r.study, r.label, r.run_id) for r in records] == [
        (c.study, c.label, c.run_id) for c in cases
    ]
    for r in records:
        res = results[r.run_id]
        assert r.status == res.status
        assert list(r.metrics) == list(ALL_METRIC_KEYS)
        stored = np.array(list(r.metrics.values()))
        assert np.array_equal(stored, np.array(res.metrics), equal_nan=True)  # bitwise
        run = read_run(out, r.run_id)
        assert np.array_equal(np.array(list(run["metrics"].values())), stored, equal_nan=True)
        assert run["n_samples"] == res.n_samples and run["Ts"] == res.Ts
    case = read_case(out, cases[0].run_id)
    assert case["controller"]["k_o"] == cases[0].case.controller.k_o
    assert case["label"] == cases[0].label
    assert records[0].params == dict(cases[0].params)
    assert records[3].given == {"controller.model.beta_e": {"scale": 0.75}}


def test_no_traces_mode(tmp_path, smoke):
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:1], TraceOptions(mode="none"))
    with h5py.File(out, "r") as f:
        assert f["run_info"]["traces"][0] == b"" and len(f["traces"]) == 0
    with pytest.raises(ResultsError, match="stored without traces"):
        read_trajectory(out, cases[0].run_id)


def test_bytes_per_run_at_the_defaults(tmp_path):
    """A 1 s run at 1 kHz with the default traces stays under 100 kB on disk."""
    spec = load_spec(ROOT / "experiments" / "nominal.yaml")
    cases = expand(spec)
    out, _ = _write(tmp_path, spec, cases)
    assert out.stat().st_size < 100e3


def _result(run_id: str, k: float):
    from ehbench.store import RunResult

    return RunResult(run_id, "ok", "", (k,) * len(ALL_METRIC_KEYS), 3, 3, 1e-3, 0.1)


def test_journal_recovers_up_to_the_last_whole_record(tmp_path):
    out = tmp_path / "r.h5"
    j = Journal.create(out, {"spec_name": "x"})
    for k in range(3):
        j.append(_result(f"{k:016x}", float(k)))
    j.close()
    size = Journal.path_for(out).stat().st_size
    with open(Journal.path_for(out), "ab") as fh:  # a kill in the middle of an append
        fh.write(b"EHJ1\x10\x00\x00\x00garbage")
    rec = Journal.recover(out)
    assert rec is not None and list(rec.index) == [f"{k:016x}" for k in range(3)]
    assert Journal.path_for(out).stat().st_size == size  # the torn tail is cut off
    assert rec.read(f"{2:016x}").metrics[0] == 2.0
    assert pending_runs(out) == 3
    rec.append(_result("ffffffffffffffff", 9.0))  # appends go on after the cut
    rec.close()
    assert pending_runs(out) == 4


def test_a_crash_between_commit_and_journal_reset_loses_nothing(tmp_path):
    """The journal is not fsynced before its reset: after a durable commit, a journal left
    whole, cut at a torn record or empty (records lost with the page cache) recommits to
    the same table, since its runs are in the file already."""
    from ehbench.store import Listing

    out = tmp_path / "r.h5"
    items = [Listing("g", i, f"g: x={i}", f"{i:016x}", "nlc", {}, {}, "{}") for i in range(4)]
    root = {"format": "ehbench-results", "format_version": 1, "spec_name": "x"}
    j = Journal.create(out, {"spec_name": "x"})
    for i in range(4):
        j.append(_result(f"{i:016x}", float(i)))
    commit(out, items, j, frozenset(), root, [{}])
    j.close()  # the process dies here, before reset()
    expected = [r.metrics["iae_Ns"] for r in read_table(out)]
    assert expected == [0.0, 1.0, 2.0, 3.0]
    journal = Journal.path_for(out)
    whole = journal.read_bytes()
    keep = frozenset(i.run_id for i in items)
    for cut in (len(whole), len(whole) - 5, len(whole) - 3 * (len(whole) // 8)):
        journal.write_bytes(whole[:cut])  # whole, torn in the last record, most records lost
        rec = Journal.recover(out)
        assert rec is not None and len(rec.index) <= 4
        commit(out, items, rec, keep, root, [{}, {}])
        rec.close()
        assert [r.metrics["iae_Ns"] for r in read_table(out)] == expected
    journal.write_bytes(whole[:cut])  # negative control: without the kept runs, some are gone
    rec = Journal.recover(out)
    assert rec is not None and len(rec.index) < 4
    commit(out, items, rec, frozenset(), root, [{}, {}])
    rec.close()
    assert len([r for r in read_table(out) if r.status == "ok"]) < 4


def test_journal_stops_at_a_corrupt_record(tmp_path):
    out = tmp_path / "r.h5"
    j = Journal.create(out, {"spec_name": "x"})
    j.append(_result("a" * 16, 1.0))
    second = Journal.path_for(out).stat().st_size
    j.append(_result("b" * 16, 2.0))
    j.append(_result("c" * 16, 3.0))
    j.close()
    data = bytearray(Journal.path_for(out).read_bytes())
    data[second + 40] ^= 0xFF  # flip a byte inside record b: its CRC no longer matches
    Journal.path_for(out).write_bytes(bytes(data))
    rec = Journal.recover(out)
    assert list(rec.index) == ["a" * 16]
    rec.close()


def test_journal_without_header_is_dropped(tmp_path):
    out = tmp_path / "r.h5"
    Journal.path_for(out).write_bytes(b"EHJ")
    assert Journal.recover(out) is None
    assert not Journal.path_for(out).exists()


def test_commit_is_atomic(tmp_path, smoke):
    """A commit that fails half-way leaves the previous file byte for byte, and no temp."""
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:2])
    before = hashlib.sha256(out.read_bytes()).hexdigest()
    journal = Journal.create(out, {"spec_name": spec.name})
    journal.append(run_case(cases[2].run_id, cases[2].case, TraceOptions()))
    journal.index[cases[2].run_id] += 7  # points into the middle of the record
    with pytest.raises(ResultsError, match="damaged"):
        commit(
            out,
            [_listing(c) for c in cases],
            journal,
            frozenset(c.run_id for c in cases),
            _root(spec),
            [{}],
        )
    journal.close()
    assert hashlib.sha256(out.read_bytes()).hexdigest() == before
    assert not list(tmp_path.glob(".*.tmp"))
    assert len(read_table(out)) == 2


def test_commit_keeps_old_runs_unlisted_ones_as_stale_and_drops_the_unkept(tmp_path, smoke):
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:3])
    old = {r.run_id: r.metrics for r in read_table(out)}
    traj_before = read_trajectory(out, cases[1].run_id)
    journal = Journal.create(out, {"spec_name": spec.name})
    journal.append(run_case(cases[3].run_id, cases[3].case, TraceOptions()))
    keep = frozenset(c.run_id for c in cases[:3])
    listed = [cases[1], cases[3], cases[2]]  # case 0 no longer listed
    n = commit(out, [_listing(c) for c in listed], journal, keep, _root(spec), [{}, {}])
    journal.remove()
    assert n == 3
    records = read_table(out)
    assert [r.run_id for r in records] == [c.run_id for c in listed]
    for r in records:
        if r.run_id in old:
            assert np.array_equal(
                list(r.metrics.values()), list(old[r.run_id].values()), equal_nan=True
            )
    got = read_trajectory(out, cases[1].run_id)
    assert all(np.array_equal(got[k], traj_before[k]) for k in got)
    assert [r.run_id for r in stale_runs(out)] == [cases[0].run_id]  # kept, not listed
    with h5py.File(out, "r") as f:
        assert sorted(stored_ids(f)) == sorted(c.run_id for c in [cases[0], *listed])
        assert len(f["metrics"]) == 4
    assert len(provenance(out)["sessions"]) == 2
    keep = frozenset(c.run_id for c in listed)  # case 0 not kept (--prune): dropped
    assert commit(out, [_listing(c) for c in listed], None, keep, _root(spec), [{}] * 3) == 3
    assert stale_runs(out) == [] and [r.run_id for r in read_table(out)] == [
        c.run_id for c in listed
    ]
    with h5py.File(out, "r") as f:
        assert sorted(stored_ids(f)) == sorted(c.run_id for c in listed)
        assert len(f["metrics"]) == 3 and "stale" not in f


def test_lock_refuses_a_second_holder_and_is_released(tmp_path):
    out = tmp_path / "r.h5"
    with lock(out):
        with pytest.raises(
            LockedError, match=rf"in use by another ehbench run \(pid {os.getpid()}"
        ):
            with lock(out):
                pass
    with lock(out):  # released
        pass
    assert not out.with_name("r.h5.lock").exists()


def test_stale_lock_file_is_taken_over(tmp_path):
    out = tmp_path / "r.h5"
    out.with_name("r.h5.lock").write_text(json.dumps({"pid": 999999, "host": "h", "since": "t"}))
    with lock(out):
        info = json.loads(out.with_name("r.h5.lock").read_text())
        assert info["pid"] == os.getpid()


def test_lock_held_by_another_process_and_freed_by_its_death(tmp_path):
    out = tmp_path / "r.h5"
    code = (
        "import sys, time; from pathlib import Path; from ehbench.store import lock\n"
        "with lock(Path(sys.argv[1])):\n    print('held', flush=True); time.sleep(60)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(LockedError, match=rf"pid {proc.pid} on "):
            with lock(out):
                pass
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        proc.stdout.close()
    assert out.with_name("r.h5.lock").exists()  # left behind by the killed holder
    t0 = time.monotonic()
    with lock(out):  # the kernel released its flock: the stale file is taken over
        pass
    assert time.monotonic() - t0 < 5


def test_reading_errors(tmp_path, smoke):
    with pytest.raises(ResultsError, match="no such results file"):
        open_results(tmp_path / "none.h5")
    (tmp_path / "text.h5").write_text("hello")
    with pytest.raises(ResultsError, match="cannot read it as HDF5"):
        open_results(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = 1
    with pytest.raises(ResultsError, match="not an ehbench results file"):
        open_results(tmp_path / "other.h5")
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:1])
    with pytest.raises(ResultsError, match=r"--study nope: not in the file \(studies: ko\)"):
        read_table(out, "nope")
    with pytest.raises(ResultsError, match="run 0000000000000000: not in"):
        read_trajectory(out, "0" * 16)


def test_tables(tmp_path, smoke):
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases)
    records = read_table(out)
    data = json.loads(metrics_json(records))
    assert len(data) == len(cases)
    assert set(data[0]) >= {"run_id", "study", "controller", "params", "status", "metrics"}
    assert list(data[0]["metrics"]) == list(ALL_METRIC_KEYS)
    nan = [k for k, v in records[0].metrics.items() if math.isnan(v)]
    assert all(data[0]["metrics"][k] is None for k in nan)
    csv = metrics_csv(records).splitlines()
    assert csv[0].split(",")[:5] == ["study", "label", "run_id", "controller", "status"]
    assert "controller.k_o" in csv[0] and len(csv) == len(cases) + 1
    md = metrics_md(records, ["overshoot_pct"])
    assert "### ko" in md and "### beta_e" in md and "| ko: k_o=500 |" in md
    assert sum(status_counts(records).values()) == len(cases)
    assert read_table(out, "beta_e")[0].label == "beta_e: beta_e=x0.75"
    # the study filter returns the file's rows of that study, in file order (the stored
    # metrics themselves are compared with the runs in test_metrics_status_and_case_are_stored)
    beta = [c.run_id for c in cases if c.study == "beta_e"]
    assert len(beta) >= 2 and len(beta) < len(cases)
    assert [r.run_id for r in read_table(out, "beta_e")] == beta
    assert CHANNELS[0] == "t"


def test_repeated_commits_do_not_grow_the_file(tmp_path):
    """The tables are rewritten at every commit; their space is reused, not leaked."""
    from ehbench.store import Listing

    out = tmp_path / "r.h5"
    items = [
        Listing("g", i, f"g: x={i}", f"{i:016x}", "nlc", {"x": i}, {"x": i}, "{}")
        for i in range(500)
    ]
    journal = Journal.create(out, {"spec_name": "x"})
    for i in range(500):
        journal.append(_result(f"{i:016x}", float(i)))
    root = {"format": "ehbench-results", "format_version": 1, "spec_name": "x"}
    commit(out, items, journal, frozenset(), root, [{}])
    journal.reset()
    keep = frozenset(i.run_id for i in items)
    sizes = []
    for _ in range(5):
        commit(out, items, journal, keep, root, [{}] * 2)
        sizes.append(out.stat().st_size)
    journal.remove()
    # free space is reused: the file never grows from one commit to the next, and settles
    # (HDF5 may first hand back some space of the initial layout)
    assert all(b <= a for a, b in zip(sizes, sizes[1:], strict=False)), sizes
    assert len(set(sizes[-3:])) == 1, sizes
    assert [r.metrics["iae_Ns"] for r in read_table(out)] == [float(i) for i in range(500)]


def test_lock_holder_names_a_live_run_only(tmp_path):
    from ehbench.store import lock_holder

    out = tmp_path / "r.h5"
    assert lock_holder(out) is None
    with lock(out):
        assert lock_holder(out).startswith(f"pid {os.getpid()} on ")
    lock_file = out.with_name("r.h5.lock")
    lock_file.write_text(json.dumps({"pid": 2**22 + 12345, "host": os.uname().nodename,
                                     "since": "t"}))  # fmt: skip
    assert lock_holder(out) is None  # a dead pid: the stale file of a killed run


# --- the run verdict beside the status ---------------------------------------------------


def test_the_verdict_is_journalled_and_stored_beside_the_status(tmp_path):
    """Every verdict goes through the journal into the /metrics column and the run's
    attribute (plain h5py), and back into RunRecord.verdict and the JSON."""
    from ehbench.sim.verdict import VERDICTS
    from ehbench.store import Listing, RunResult, verdict_counts

    out = tmp_path / "r.h5"
    results = [
        RunResult(f"{j:016x}", "error" if v == "error" else "ok", "", (1.0,) * len(ALL_METRIC_KEYS),
                  3, 3, 1e-3, 0.1, verdict=v)
        for j, v in enumerate(VERDICTS)
    ]  # fmt: skip
    journal = Journal.create(out, {"spec_name": "x"})
    for r in results:
        journal.append(r)
    journal.close()
    rec = Journal.recover(out)
    assert [rec.read(r.run_id).verdict for r in results] == list(VERDICTS)  # round trip
    items = [Listing("g", j, f"g: {j}", r.run_id, "nlc", {}, {}, "{}") for j, r in
             enumerate(results)]  # fmt: skip
    root = {"format": "ehbench-results", "format_version": 1, "spec_name": "x"}
    commit(out, items, rec, frozenset(), root, [{}])
    rec.remove()
    with h5py.File(out, "r") as f:
        names = f["metrics"].dtype.names
        assert names[:4] == ("run_id", "status", "verdict", "message")
        assert [v.decode() for v in f["metrics"]["verdict"]] == list(VERDICTS)
    records = read_table(out)
    assert [r.verdict for r in records] == list(VERDICTS)
    assert [read_run(out, r.run_id)["verdict"] for r in results] == list(VERDICTS)
    data = json.loads(metrics_json(records))
    assert [d["verdict"] for d in data] == list(VERDICTS)
    assert list(data[0])[:8] == ["run_id", "study", "label", "controller", "params", "given",
                                 "status", "verdict"]  # fmt: skip
    assert verdict_counts(records) == dict.fromkeys(VERDICTS, 1)
    csv = metrics_csv(records).splitlines()
    assert csv[0].split(",")[:6] == ["study", "label", "run_id", "controller", "status", "verdict"]
    assert csv[2].split(",")[4:6] == ["ok", "limit_cycle"]
    assert "| g: 1 | ok | limit_cycle |" in metrics_md(records, ["iae_Ns"])
    # a later commit that keeps these runs (a byte copy, rows read back) keeps the verdicts
    commit(out, items, None, frozenset(r.run_id for r in results), root, [{}, {}])
    assert [r.verdict for r in read_table(out)] == list(VERDICTS)


def test_a_journal_written_before_verdicts_still_recovers(tmp_path):
    """An old record has no "verdict" in its meta: it decodes with verdict '' and is stored
    with the verdict derived from its status (n/a, unstable, error)."""
    from ehbench.store import Listing
    from ehbench.store.journal import _frame

    out = tmp_path / "r.h5"
    Journal.create(out, {"spec_name": "x"}).close()
    statuses = ("ok", "unstable: end stop", "error")
    with open(Journal.path_for(out), "ab") as fh:
        for j, status in enumerate(statuses):
            meta = {"run_id": f"{j:016x}", "status": status, "message": "", "n_samples": 3,
                    "n_planned": 3, "Ts": 1e-3, "kernel_s": 0.1, "pack_s": 0.0,
                    "traceback": "", "n_metrics": len(ALL_METRIC_KEYS)}  # fmt: skip
            payload = np.full(len(ALL_METRIC_KEYS), float(j), dtype="<f8").tobytes()
            fh.write(_frame(json.dumps(meta).encode(), payload))
    rec = Journal.recover(out)
    assert rec is not None and len(rec.index) == 3
    assert rec.read(f"{0:016x}").verdict == ""
    items = [Listing("g", j, f"g: {j}", f"{j:016x}", "nlc", {}, {}, "{}") for j in range(3)]
    root = {"format": "ehbench-results", "format_version": 1, "spec_name": "x"}
    commit(out, items, rec, frozenset(), root, [{}])
    rec.remove()
    assert [r.verdict for r in read_table(out)] == ["n/a", "unstable", "error"]
    assert [r.metrics["iae_Ns"] for r in read_table(out)] == [0.0, 1.0, 2.0]


# --- checksums of committed files (issue 16) ------------------------------------------------


def test_a_commit_records_a_checksum_that_readers_verify(tmp_path, smoke):
    from ehbench.store.checksum import file_digest, sidecar_path

    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:2])
    side = json.loads(sidecar_path(out).read_text())
    assert side["accepted"] == [list(file_digest(out))]
    assert len(read_table(out)) == 2  # verified and read
    data = bytearray(out.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped bit pattern, the size unchanged
    out.write_bytes(bytes(data))
    for reader in (read_table, provenance, open_results):
        with pytest.raises(ResultsError, match=r"^damaged results file .*: checksum mismatch"):
            reader(out)
    sidecar_path(out).unlink()  # a file without a sidecar is read as before (if h5py can)
    try:
        read_table(out)
    except ResultsError as exc:
        assert "checksum" not in str(exc)


def test_a_kill_between_rename_and_sidecar_leaves_a_sidecar_that_accepts_the_file(tmp_path, smoke):
    """The sidecar is staged (new and current accepted) before the rename and settled after
    it: at each of the three moments a kill can stop the commit, the file in place verifies."""
    from ehbench.store import checksum

    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:1])
    old = checksum.file_digest(out)
    new_file = tmp_path / "new.h5"
    _write(tmp_path, spec, cases[:2], name="new.h5")
    new = checksum.file_digest(new_file)
    checksum.stage(out, new)  # killed here: the old file in place, staged sidecar
    assert checksum.verify(out)
    os.replace(new_file, out)  # killed here: the new file in place, staged sidecar
    assert checksum.verify(out)
    checksum.settle(out, new)
    assert json.loads(checksum.sidecar_path(out).read_text())["accepted"] == [list(new)]
    assert checksum.verify(out) and old != new


def test_the_analysis_step_keeps_the_sidecar_in_step(tmp_path, smoke):
    from ehbench.store import AnalysisGroup, write_analyses
    from ehbench.store.checksum import file_digest, sidecar_path

    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:1])
    before = file_digest(out)
    write_analyses(out, [AnalysisGroup("ko", {"kind": "x"}, ())])
    assert json.loads(sidecar_path(out).read_text())["accepted"] == [list(file_digest(out))]
    assert file_digest(out) != before
    assert len(read_table(out)) == 1


def test_a_damaged_file_is_not_copied_into_the_next_version(tmp_path, smoke):
    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:2])
    data = bytearray(out.read_bytes())
    data[100] ^= 0xFF
    out.write_bytes(bytes(data))
    with pytest.raises(ResultsError, match="checksum mismatch"):
        commit(out, [_listing(c) for c in cases[:2]], None,
               frozenset(c.run_id for c in cases[:2]), _root(spec), [{}])  # fmt: skip
    assert out.read_bytes() == bytes(data)  # the damage stays visible, not blessed


def test_checksum_cost_and_cache(tmp_path, smoke):
    """A verified file is hashed once per process; a changed one is hashed again."""
    from ehbench.store import checksum

    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases[:1])
    calls = []
    real = checksum.file_digest

    def counting(path):
        calls.append(path)
        return real(path)

    checksum._verified.clear()
    try:
        checksum.file_digest = counting
        for _ in range(3):
            read_table(out)
        assert len(calls) == 1
        os.utime(out, ns=(1, 1))  # same bytes, another mtime: checked again
        read_table(out)
        assert len(calls) == 2
    finally:
        checksum.file_digest = real


def test_the_heap_scan_passes_sound_files_and_old_ones(tmp_path, smoke):
    """Negative control of the heap scan: the files ehbench writes, and the committed file of
    format v1 without a sidecar, pass it."""
    from ehbench.store.checksum import check_heaps

    spec, cases = smoke
    out, _ = _write(tmp_path, spec, cases)
    check_heaps(out)
    check_heaps(ROOT / "tests" / "data" / "smoke-v1.h5")
    assert len(read_table(ROOT / "tests" / "data" / "smoke-v1.h5")) > 0


def test_show_on_a_file_that_exists_only_as_a_journal(tmp_path):
    from typer.testing import CliRunner

    from ehbench.cli import app

    out = tmp_path / "r.h5"
    j = Journal.create(out, {"spec_name": "x"})
    for k in range(2):
        j.append(_result(f"{k:016x}", 1.0))
    j.close()
    res = CliRunner().invoke(app, ["show", str(out)])
    assert res.exit_code == 0, res.output
    assert "2 finished runs wait in r.h5.journal" in res.stdout
    assert "`ehbench run` again commits them" in res.stdout
    res = CliRunner().invoke(app, ["show", str(tmp_path / "none.h5")])  # control: no journal
    assert res.exit_code == 2 and "no such results file" in res.stderr


@pytest.mark.parametrize("codec", ["lz4", "zlib"])
def test_runs_share_a_dataset_from_chunk_boundaries_and_a_short_run_pads_its_last_chunk(
    tmp_path, codec
):
    """Format 2: runs of one trace layout go into one dataset, each from a chunk boundary;
    a run that stopped early (120 of 301 planned samples) has the planned chunk length and a
    last chunk padded with zeros, which its slice does not include and the next run does not
    overlap; several chunks per run (20000 samples) too."""
    from ehbench.store import Listing, RunResult, pack_trace

    rng = np.random.default_rng(7)
    opts = TraceOptions(codec=codec)
    lengths = {"a" * 16: (301, 301), "b" * 16: (120, 301), "c" * 16: (301, 301),
               "d" * 16: (20000, 20000)}  # fmt: skip
    data = {rid: rng.standard_normal((n, len(CHANNELS))) for rid, (n, _) in lengths.items()}
    results = [
        RunResult(rid, "ok" if n == p else "unstable: x", "", (1.0,) * len(ALL_METRIC_KEYS),
                  n, p, 1e-3, 0.1, trace=pack_trace(data[rid], opts, p))
        for rid, (n, p) in lengths.items()
    ]  # fmt: skip
    assert results[1].trace.chunk_len == results[0].trace.chunk_len == 301
    assert pack_trace(data["b" * 16], opts).chunk_len == 120  # without n_planned: its own
    out = tmp_path / "r.h5"
    items = [Listing("g", j, f"g: {j}", r.run_id, "nlc", {}, {}, "{}") for j, r in
             enumerate(results)]  # fmt: skip
    journal = Journal.create(out, {})
    for r in results:
        journal.append(r)
    commit(out, items, journal, frozenset(), {"spec_name": "x"}, [{}])
    journal.remove()
    core = [CHANNELS.index(c) for c in CORE_CHANNELS]
    for rid, (n, _) in lengths.items():
        got = read_trajectory(out, rid)
        assert all(
            np.array_equal(got[c], data[rid][:, k])
            for c, k in zip(CORE_CHANNELS, core, strict=True)
        )
        assert got["t"].shape == (n,)
    if codec == "lz4":
        import hdf5plugin  # noqa: F401
    with h5py.File(out, "r") as f:
        rows = {r["run_id"].decode(): r for r in f["run_info"][()]}
        assert sorted(f["traces"]) == ["7x301-float64-" + codec, "7x8192-float64-" + codec]
        assert [int(rows[c * 16]["start"]) for c in "abc"] == [0, 301, 602]
        d = f["traces"]["7x301-float64-" + codec]
        assert d.shape == (7, 903) and d.id.get_num_chunks() == 3
        assert not d[:, 301 + 120 : 602].any()  # the padding: zeros
        big = f["traces"]["7x8192-float64-" + codec]
        assert big.shape == (7, 3 * 8192) and int(rows["d" * 16]["n_stored"]) == 20000


def test_space_of_replaced_runs_is_reclaimed_once_it_exceeds_the_runs_own(
    tmp_path, smoke, monkeypatch
):
    """Replacing runs leaves their old chunks and text unreferenced; a commit that finds more
    unreferenced bytes than referenced ones (and more than REWRITE_WASTE) rewrites the file
    with the kept runs only. Negative control: with the default threshold (16 MiB) these
    small files only grow."""
    from ehbench.store import write

    spec, cases = smoke
    cases = cases[:3]
    results = {c.run_id: run_case(c.run_id, c.case, TraceOptions()) for c in cases}
    items = [_listing(c) for c in cases]
    keep = frozenset(results)

    def replace_all(out):
        journal = Journal.create(out, {})
        for r in results.values():
            journal.append(r)
        commit(out, items, journal, keep, _root(spec), [{}])
        journal.remove()
        return out.stat().st_size

    sizes, default = {}, write.REWRITE_WASTE
    for threshold in (default, 0):
        monkeypatch.setattr(write, "REWRITE_WASTE", threshold)
        out, _ = _write(tmp_path, spec, cases, results=results, name=f"r{threshold}.h5")
        sizes[threshold] = [out.stat().st_size] + [replace_all(out) for _ in range(6)]
        for c in cases:
            traj = simulate(c.case)
            got = read_trajectory(out, c.run_id)
            assert all(np.array_equal(got[k], traj[k]) for k in CORE_CHANNELS)
        assert [r.run_id for r in read_table(out)] == [c.run_id for c in cases]
    grown, kept = sizes[default], sizes[0]
    step = grown[1] - grown[0]  # the runs' traces and text, written again
    assert all(b - a > 0.9 * step for a, b in zip(grown, grown[1:], strict=False))
    assert kept[:3] == grown[:3]  # waste up to the runs' own size: copied as it is
    assert kept[3] < kept[2] and max(kept) == kept[2] and kept[-1] < grown[-1] / 2


def test_the_waste_of_a_file_without_traces_is_counted_at_its_stored_size(tmp_path, smoke):
    """With --traces none, /text is most of a run: its referenced part is estimated at the
    compression /text has, as the trace columns are (review S2: raw lengths against the
    compressed storage put a file's live runs at several times their stored size, so that
    waste was reclaimed only at about ten times the live size). Two full replacements leave
    about twice the live bytes unreferenced."""
    from ehbench.store import write

    spec, cases = smoke
    opts = TraceOptions(mode="none")
    results = {c.run_id: run_case(c.run_id, c.case, opts) for c in cases}
    items = [_listing(c) for c in cases]
    keep = frozenset(results)
    out, _ = _write(tmp_path, spec, cases, opts=opts, results=results)
    with h5py.File(out, "r") as f:
        waste0, used0 = write._waste(f, set(keep))
    for _ in range(2):
        journal = Journal.create(out, {})
        for r in results.values():
            journal.append(r)
        commit(out, items, journal, keep, _root(spec), [{}])
        journal.remove()
    with h5py.File(out, "r") as f:
        waste, used = write._waste(f, set(keep))
        stored = f["text"].id.get_storage_size()
    assert abs(waste0) <= 0.05 * used0  # nothing replaced yet: all of /text is referenced
    assert used == pytest.approx(stored / 3, rel=0.1)
    assert waste == pytest.approx(2 * used, rel=0.1)


def _rowwise_table(path):
    """read_table's records the plain way, row by row (each /index row joined with its
    /metrics row by run id): the reference for the column-wise join of ehbench.store.read."""
    with h5py.File(path, "r") as f:
        index, metrics = f["index"][()], f["metrics"][()]
        keys = json.loads(f.attrs["metric_keys"])
    by_run = {r["run_id"].decode(): r for r in metrics}
    out = []
    for row in index:
        m = by_run[row["run_id"].decode()]
        out.append((row["run_id"].decode(), row["study"].decode(), int(row["position"]),
                    row["label"].decode(), row["controller"].decode(), json.loads(row["params"]),
                    json.loads(row["given"]), m["status"].decode(), m["message"].decode(),
                    [float(m[k]) for k in keys], m["verdict"].decode()))  # fmt: skip
    return out


def test_read_table_joins_column_wise_as_row_by_row(tmp_path, smoke):
    """Runs listed twice, an error run (NaN metrics, a non-ASCII message), a study filter:
    the column-wise read gives what a row-by-row reading of the same tables gives."""
    from ehbench.store import RunResult

    spec, cases = smoke
    results = {c.run_id: _result(c.run_id, float(j)) for j, c in enumerate(cases)}
    bad = cases[1].run_id
    nan = (math.nan,) * len(ALL_METRIC_KEYS)
    results[bad] = RunResult(bad, "error", "ValueError: Δp < 0 at t = 0.1 s", nan, 0, 0, 1e-3,
                             0.0, verdict="error")  # fmt: skip
    listed = [*cases, cases[0]]  # case 0 listed twice, as a spec may
    out, _ = _write(tmp_path, spec, listed, results=results)
    got = [(r.run_id, r.study, r.position, r.label, r.controller, r.params, r.given, r.status,
            r.message, list(r.metrics.values()), r.verdict) for r in read_table(out)]  # fmt: skip
    want = _rowwise_table(out)
    assert len(got) == len(want) == len(listed)
    for g, w in zip(got, want, strict=True):
        assert g[:9] == w[:9] and g[10] == w[10]
        assert np.array_equal(g[9], w[9], equal_nan=True)
    assert any(math.isnan(x) for x in got[1][9]) and got[1][8].startswith("ValueError: Δp")
    study = cases[-1].study
    assert [r.run_id for r in read_table(out, study)] == [w[0] for w in want if w[1] == study]


def test_index_rows_made_as_runs_arrive_equal_those_of_one_commit(tmp_path, smoke):
    """The Writer makes each /index row when its run is added; a file committed twice along
    the way has the /index and /metrics bytes of a file committed once at the end."""
    from ehbench.store import Writer

    spec, cases = smoke
    results = {c.run_id: _result(c.run_id, float(j)) for j, c in enumerate(cases)}
    listings = [_listing(c) for c in [*cases, cases[0]]]
    once, twice = tmp_path / "once.h5", tmp_path / "twice.h5"
    w = Writer(once, listings, frozenset(), 0)
    for c in cases:
        w.add(results[c.run_id])
    w.commit(_root(spec), [{}])
    w = Writer(twice, listings, frozenset(), 0)
    for j, c in enumerate(cases):
        w.add(results[c.run_id])
        if j in (0, len(cases) // 2):
            w.commit(_root(spec), [{}])
    w.commit(_root(spec), [{}])
    with h5py.File(once, "r") as a, h5py.File(twice, "r") as b:
        for name in ("index", "metrics"):
            assert a[name].dtype == b[name].dtype
            assert a[name][()].tobytes() == b[name][()].tobytes(), name
        assert len(a["index"]) == len(listings)


def test_a_commit_of_no_runs_writes_empty_tables(tmp_path, smoke):
    """A run that stored nothing (every task failed before a result) still commits a
    readable file: /index and /metrics with no rows."""
    spec, cases = smoke
    out = tmp_path / "none.h5"
    assert commit(out, [_listing(c) for c in cases], None, frozenset(), _root(spec), [{}]) == 0
    assert read_table(out) == []
    with h5py.File(out, "r") as f:
        assert len(f["index"]) == 0 and len(f["metrics"]) == 0
        assert set(ALL_METRIC_KEYS) <= set(f["metrics"].dtype.names)


@pytest.mark.parametrize(
    "texts",
    [['{"a": 1.5, "b": [1, 2]}', " {} ", '{"c": NaN}'], ['{"a":[1', "2]}", "{},{}"], [""]],
    ids=["valid", "joined-valid", "empty"],
)
def test_a_json_column_decodes_as_json_loads_does_row_by_row(texts):
    """read_table's column decode (ehbench.store.read._json_column) gives json.loads of
    each text, and raises where one of them does (texts that would join into a valid
    array of as many values included)."""
    from ehbench.store.read import _json_column

    try:
        want = [json.loads(t) for t in texts]
    except json.JSONDecodeError:
        with pytest.raises(json.JSONDecodeError):
            _json_column(texts)
        return
    got = _json_column(texts)
    assert json.dumps(got) == json.dumps(want)
