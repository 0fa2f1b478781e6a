"""The runner (ehbench.study.runner): resume by run id, reruns of changed cases, --force, errors as
results, --fail-fast, Ctrl-C, journal recovery, periodic commits, and -j1 == -j2 bitwise."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from ehbench.sim.evaluate import evaluate as real_evaluate
from ehbench.store import (
    Journal,
    ResultsError,
    TraceOptions,
    pending_runs,
    provenance,
    read_run,
    read_table,
    read_trajectory,
)
from ehbench.store.runs import stored_ids
from ehbench.study import runner
from ehbench.study.groups import expand, unique_cases
from ehbench.study.runner import RunOptions, run_case, run_study
from ehbench.study.schedule import resolve_chunk, resolve_jobs
from ehbench.study.spec import load_spec

SPEC = """\
name: {name}
rig: {{preset: paper}}
controller:
  kind: nlc
  k_o: 750 1/s
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}}
sim: {{Ts: 1 ms, duration: 0.3 s}}
groups:
  ko:
    vary: {{controller.k_o: [500, 750]}}
  beta:
    vary: {{controller.model.beta_e: {{scale: [0.8, 1.0]}}}}
"""


def _spec(tmp_path: Path, overrides=(), name="t"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(SPEC.format(name=name))
    return load_spec(path, list(overrides))


def _metrics(out: Path) -> dict[str, np.ndarray]:
    return {r.run_id: np.array(list(r.metrics.values())) for r in read_table(out)}


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_run_lists_every_case_and_stores_each_run_once(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    s = run_study(spec, out, RunOptions(n_jobs=1))
    cases = expand(spec)
    assert (s.n_listed, s.n_unique, s.n_run, s.n_skipped, s.n_stored) == (4, 3, 3, 0, 3)
    assert s.counts == {"ok": 3, "unstable": 0, "error": 0} and s.exit_code == 0
    records = read_table(out)
    assert [(r.study, r.label, r.run_id) for r in records] == [
        (c.study, c.label, c.run_id) for c in cases
    ]
    with h5py.File(out, "r") as f:
        assert sorted(stored_ids(f)) == sorted({c.run_id for c in cases})
        assert len(f["metrics"]) == 3
    assert not Journal.path_for(out).exists() and not out.with_name("r.h5.lock").exists()
    # the stored metrics are those of the case, computed independently here
    c = cases[0]
    _, m = real_evaluate(c.case)
    assert np.array_equal(_metrics(out)[c.run_id], np.array(list(m.values())), equal_nan=True)


def test_rerun_skips_completed_cases_and_writes_nothing(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    run_study(spec, out, RunOptions(n_jobs=1))
    before = _sha(out)
    s = run_study(spec, out, RunOptions(n_jobs=1))
    assert (s.n_run, s.n_skipped) == (0, 3)
    assert _sha(out) == before


def test_a_changed_case_is_rerun_and_the_rest_kept(tmp_path):
    out = tmp_path / "r.h5"
    run_study(_spec(tmp_path), out, RunOptions(n_jobs=1))
    old = _metrics(out)
    changed = _spec(tmp_path, ["groups.ko.vary.controller.k_o=[600, 750]"])
    s = run_study(changed, out, RunOptions(n_jobs=1))
    assert (s.n_run, s.n_skipped, s.n_dropped, s.n_stale, s.n_stored) == (1, 2, 0, 1, 3)
    new = _metrics(out)
    kept = set(old) & set(new)
    assert len(kept) == 2 and all(np.array_equal(old[k], new[k], equal_nan=True) for k in kept)
    assert [r.label for r in read_table(out, "ko")] == ["ko: k_o=600", "ko: k_o=750"]


def test_force_reruns_every_case(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    run_study(spec, out, RunOptions(n_jobs=1))
    old = _metrics(out)
    s = run_study(spec, out, RunOptions(n_jobs=1, force=True))
    assert (s.n_run, s.n_skipped) == (3, 0)
    assert _same(old, _metrics(out))  # and the same numbers again
    assert len(provenance(out)["sessions"]) == 1  # a forced run starts the file afresh


def test_an_output_of_another_spec_is_not_overwritten(tmp_path):
    out = tmp_path / "r.h5"
    run_study(_spec(tmp_path, name="first"), out, RunOptions(n_jobs=1))
    before = _sha(out)
    with pytest.raises(ResultsError, match=r"made from spec 'first', not 'second'; use --force"):
        run_study(_spec(tmp_path, name="second"), out, RunOptions(n_jobs=1))
    assert _sha(out) == before
    s = run_study(_spec(tmp_path, name="second"), out, RunOptions(n_jobs=1, force=True))
    assert s.n_run == 3 and provenance(out)["spec_name"] == "second"


def _failing_for(run_ids: set[str], exc: BaseException):
    def fake(case):
        if case.run_id() in run_ids:
            raise exc
        return real_evaluate(case)

    return fake


def test_an_exception_is_an_error_result_and_is_retried(tmp_path, monkeypatch):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    bad = expand(spec)[2].run_id  # beta x0.8
    monkeypatch.setattr(runner, "evaluate", _failing_for({bad}, ValueError("boom")))
    s = run_study(spec, out, RunOptions(n_jobs=1, chunk_size=1))
    assert s.counts == {"ok": 2, "unstable": 0, "error": 1} and s.exit_code == 1
    assert s.errors == ((bad, "beta: beta_e=x0.8", "ValueError: boom"),)
    rec = {r.run_id: r for r in read_table(out)}
    assert rec[bad].status == "error" and rec[bad].message == "ValueError: boom"
    assert all(math.isnan(v) for v in rec[bad].metrics.values())
    monkeypatch.setattr(runner, "evaluate", real_evaluate)
    s = run_study(spec, out, RunOptions(n_jobs=1))
    assert (s.n_run, s.n_skipped, s.exit_code) == (1, 2, 0)
    assert {r.status for r in read_table(out)} == {"ok"}


def test_fail_fast_stops_at_the_first_error(tmp_path, monkeypatch):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    first = expand(spec)[0].run_id
    monkeypatch.setattr(runner, "evaluate", _failing_for({first}, RuntimeError("x")))
    s = run_study(spec, out, RunOptions(n_jobs=1, chunk_size=1, fail_fast=True))
    assert s.stopped and s.n_run == 1 and s.exit_code == 1
    assert [r.status for r in read_table(out)] == ["error"]


def test_ctrl_c_keeps_what_finished(tmp_path, monkeypatch):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    third = unique_cases(expand(spec))[2].run_id
    monkeypatch.setattr(runner, "evaluate", _failing_for({third}, KeyboardInterrupt()))
    s = run_study(spec, out, RunOptions(n_jobs=1, chunk_size=1))
    assert s.interrupted and s.exit_code == 130 and (s.n_run, s.n_stored) == (2, 2)
    assert len({r.run_id for r in read_table(out)}) == 2
    assert not Journal.path_for(out).exists()
    assert provenance(out)["sessions"][-1]["state"] == "interrupted"
    monkeypatch.setattr(runner, "evaluate", real_evaluate)
    s = run_study(spec, out, RunOptions(n_jobs=1))
    assert (s.n_run, s.n_skipped) == (1, 2)


def test_the_journal_of_a_killed_run_is_committed_first(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    todo = unique_cases(expand(spec))
    journal = Journal.create(out, {"spec_name": spec.name, "started": "then", "n_jobs": 1})
    for c in todo[:2]:  # what a run killed after two cases leaves
        journal.append(run_case(c.run_id, c.case, TraceOptions()))
    journal.close()
    assert pending_runs(out) == 2
    s = run_study(spec, out, RunOptions(n_jobs=1))
    assert (s.n_recovered, s.n_run, s.n_skipped) == (2, 1, 2)
    states = [x["state"] for x in provenance(out)["sessions"]]
    assert states == ["interrupted", "done"]
    fresh = tmp_path / "fresh.h5"
    run_study(spec, fresh, RunOptions(n_jobs=1))
    assert _same(_metrics(out), _metrics(fresh))


def test_a_kill_between_the_final_commit_and_the_journal_removal_loses_nothing(
    tmp_path, monkeypatch
):
    """The final commit does not empty the journal (it is removed next): a run killed in
    between leaves a journal of runs the file holds. The next run knows that session's final
    commit (its last session, done) and drops the journal: nothing recovered or rerun, no
    false interrupted session, the file untouched."""
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    monkeypatch.setattr(Journal, "remove", lambda self: self.close())  # the kill
    first = run_study(spec, out, RunOptions(n_jobs=1))
    monkeypatch.undo()
    assert pending_runs(out) == first.n_run == 3
    before, sha = _metrics(out), _sha(out)
    s = run_study(spec, out, RunOptions(n_jobs=1))
    assert (s.n_recovered, s.n_run) == (0, 0)
    assert pending_runs(out) == 0 and not Journal.path_for(out).exists()
    assert [x["state"] for x in provenance(out)["sessions"]] == ["done"]
    assert _sha(out) == sha and _same(_metrics(out), before)


@pytest.mark.parametrize("first", ["old handle", "new path"])
def test_a_handle_held_open_across_a_commit_reads_its_own_version(tmp_path, first):
    """What the store remembers of a file is keyed by the file a handle has open: a reader
    (a notebook) holding the old version across a commit and a reader of the new one by
    path each get their own version's runs, in either order (review M1)."""
    out = tmp_path / "r.h5"
    run_study(_spec(tmp_path), out, RunOptions(n_jobs=1))
    old = h5py.File(out, "r")
    try:
        old_ids = {r.run_id for r in read_table(old)}
        run_study(_spec(tmp_path, ["groups.ko.vary.controller.k_o=[600, 750]"]), out,
                  RunOptions(n_jobs=1))  # fmt: skip
        new_ids = {r.run_id for r in read_table(out)} - old_ids
        assert len(new_ids) == 1
        gone = old_ids - {r.run_id for r in read_table(out)}
        for _ in range(2):
            if first == "old handle":
                assert all(read_run(old, rid)["status"] == "ok" for rid in old_ids)
            for rid in new_ids:
                assert read_run(out, rid)["status"] == "ok"
                with pytest.raises(ResultsError, match="not in"):
                    read_run(old, rid)
            first = "old handle"
        assert not gone or all(read_run(old, rid)["status"] == "ok" for rid in gone)
    finally:
        old.close()


def test_periodic_commits_keep_the_file_readable_while_running(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    seen = []

    class Probe:
        def start(self, name, total, skipped, n_jobs):
            pass

        def advance(self, results):  # called before the commit of these results
            seen.append(len({r.run_id for r in read_table(out)}) if out.exists() else 0)

        def stop(self):
            pass

    run_study(spec, out, RunOptions(n_jobs=1, chunk_size=1, commit_every=0.0), Probe())
    assert seen == [0, 1, 2]  # runs committed before each result


def test_serial_and_parallel_runs_are_bitwise_identical(tmp_path):
    spec = _spec(tmp_path)
    a, b = tmp_path / "j1.h5", tmp_path / "j2.h5"
    sa = run_study(spec, a, RunOptions(n_jobs=1))
    sb = run_study(spec, b, RunOptions(n_jobs=2, chunk_size=1))
    assert (sa.n_jobs, sb.n_jobs) == (1, 2)
    assert [(r.study, r.label, r.run_id, r.status) for r in read_table(a)] == [
        (r.study, r.label, r.run_id, r.status) for r in read_table(b)
    ]
    assert _same(_metrics(a), _metrics(b))
    for rid in _metrics(a):
        ta, tb = read_trajectory(a, rid), read_trajectory(b, rid)
        assert all(np.array_equal(ta[k], tb[k]) for k in ta)


def test_job_and_chunk_choices():
    spec_cases = [
        c.case for c in expand(load_spec(Path(__file__).parents[1] / "experiments" / "smoke.yaml"))
    ]
    assert resolve_jobs(0, spec_cases) == 1  # too short to pay for a pool
    assert resolve_jobs(2, spec_cases) == 2
    assert resolve_jobs(-1, spec_cases) >= 1
    assert resolve_jobs(8, spec_cases[:3]) == 3  # never more workers than cases
    many = spec_cases * 200
    assert resolve_chunk(0, many, 2) == math.ceil(len(many) / 8)  # 4 tasks per worker
    assert resolve_chunk(7, many, 2) == 7
    assert resolve_chunk(0, spec_cases, 1) >= 1


def test_a_broken_pool_keeps_what_finished_and_says_so(tmp_path, monkeypatch):
    """A worker that dies (joblib raises TerminatedWorkerError) stops the run: what finished
    is committed, RunError tells to run again, and the next run completes the study."""
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    real_stream = runner.stream

    def dying(chunks, traces, n_jobs):
        gen = real_stream(chunks, traces, n_jobs)
        yield next(gen)
        gen.close()
        raise RuntimeError("A worker process managed by the executor was unexpectedly terminated")

    monkeypatch.setattr(runner, "stream", dying)
    with pytest.raises(runner.RunError, match=r"unexpectedly terminated; the runs that finished"):
        run_study(spec, out, RunOptions(n_jobs=1, chunk_size=1))
    assert len(read_table(out)) == 1 and not Journal.path_for(out).exists()
    monkeypatch.setattr(runner, "stream", real_stream)
    s = run_study(spec, out, RunOptions(n_jobs=1))
    assert (s.n_run, s.n_skipped) == (2, 1)


@pytest.mark.parametrize(
    ("n", "largest", "jobs"), [(200, 25, 2), (13, 4, 2), (1000, 64, 4), (1, 5, 2)]
)
def test_guided_chunks_cover_every_case_and_end_small(n, largest, jobs):
    from ehbench.study.schedule import chunk_sizes

    sizes = chunk_sizes(n, largest, jobs, fixed=False)
    assert sum(sizes) == n and max(sizes) <= largest
    assert sizes == sorted(sizes, reverse=True)  # large tasks first
    assert sizes[-1] == 1  # the last task is one case: little waiting at the end
    assert chunk_sizes(n, largest, jobs, fixed=True) == [
        min(largest, n - i) for i in range(0, n, largest)
    ]


def test_every_run_has_its_verdict_counted_stored_and_in_the_session(tmp_path, monkeypatch):
    """The verdict is computed in the work unit from the trajectory (independently here:
    run_verdict on a fresh simulation), stored, counted in the summary and the session; a
    case that raised has verdict error."""
    from ehbench.sim.simulate import simulate
    from ehbench.sim.verdict import VERDICTS, run_verdict

    spec = _spec(tmp_path, ["groups.ko.vary.controller.k_o=[500, 2000]"])
    out = tmp_path / "r.h5"
    cases = unique_cases(expand(spec))
    bad = cases[-1].run_id
    monkeypatch.setattr(runner, "evaluate", _failing_for({bad}, ValueError("boom")))
    s = run_study(spec, out, RunOptions(n_jobs=1, chunk_size=1))
    expected = {c.run_id: run_verdict(simulate(c.case), c.case) for c in cases}
    expected[bad] = "error"
    assert "ok" in expected.values() and len(set(expected.values())) >= 3  # k_o = 2000 is not ok
    assert {r.run_id: r.verdict for r in read_table(out)} == expected
    tally = {v: list(expected.values()).count(v) for v in VERDICTS}
    assert s.verdicts == tally and sum(s.verdicts.values()) == s.n_run
    assert provenance(out)["sessions"][-1]["verdicts"] == tally
    res = run_case(bad, next(c.case for c in cases if c.run_id == bad), TraceOptions())
    assert (res.status, res.verdict) == ("error", "error")
