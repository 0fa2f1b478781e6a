"""Nothing stored is lost without asking (issue 15): a rerun with a changed spec keeps the
runs the spec no longer lists as stale runs (``store.stale_runs``), which the report and the
regression ignore (``read_table``); ``RunOptions(prune=True)`` drops them. And a results path
must end in .h5 or .hdf5."""

from __future__ import annotations

import hashlib
from pathlib import Path

import h5py
import numpy as np
import pytest

from ehbench import store
from ehbench.analysis import regress as rg
from ehbench.store import ResultsError, read_table, read_trajectory, stale_runs
from ehbench.store.layout import check_writable
from ehbench.store.runs import stored_ids
from ehbench.study.runner import RunOptions, run_study
from ehbench.study.spec import load_spec

SPEC = """\
name: t
rig: {{preset: paper}}
controller: {{kind: nlc, k_o: 750 1/s}}
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.01 s, t_off: 0.03 s, T: 0.005 s}}
sim: {{Ts: 1 ms, duration: 0.04 s}}
groups:
  ko:
    vary: {{controller.k_o: [{gains}]}}
"""


def _spec(tmp_path: Path, gains: str):
    path = tmp_path / "t.yaml"
    path.write_text(SPEC.format(gains=gains))
    return load_spec(path)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_runs_no_longer_in_the_spec_stay_as_stale_until_pruned(tmp_path):
    out = tmp_path / "r.h5"
    first = run_study(_spec(tmp_path, "500, 750, 1000"), out, RunOptions(n_jobs=1))
    assert (first.n_run, first.n_stale, first.n_dropped) == (3, 0, 0)
    old = {r.label: r for r in read_table(out)}
    traces = {r.label: read_trajectory(out, r.run_id)["F"] for r in old.values()}

    s = run_study(_spec(tmp_path, "750"), out, RunOptions(n_jobs=1))
    assert (s.n_run, s.n_skipped, s.n_stale, s.n_dropped, s.n_stored) == (0, 1, 2, 0, 1)
    assert s.store_notes == ["kept 2 runs no longer in the spec (stale; --prune drops them)"]
    assert [r.label for r in read_table(out)] == ["ko: k_o=750"]  # what report/regress read
    stale = {r.label: r for r in stale_runs(out)}
    assert sorted(stale) == ["ko: k_o=1000", "ko: k_o=500"]
    for label, r in stale.items():  # bit for bit what was stored: metrics and traces
        assert r.run_id == old[label].run_id and r.status == old[label].status
        assert np.array_equal(list(r.metrics.values()), list(old[label].metrics.values()),
                              equal_nan=True)  # fmt: skip
        assert np.array_equal(read_trajectory(out, r.run_id)["F"], traces[label])
    assert len(rg.read_runs(out)[0]) == 1  # regress ignores the stale runs

    before = _sha(out)  # the same changed spec again: nothing to run, nothing rewritten
    again = run_study(_spec(tmp_path, "750"), out, RunOptions(n_jobs=1))
    assert (again.n_run, again.n_stale) == (0, 2) and _sha(out) == before

    back = run_study(_spec(tmp_path, "500, 750"), out, RunOptions(n_jobs=1))  # a stale run
    assert (back.n_run, back.n_skipped, back.n_stale) == (0, 2, 1)  # is listed again, reused
    assert [r.label for r in stale_runs(out)] == ["ko: k_o=1000"]

    pruned = run_study(_spec(tmp_path, "500, 750"), out, RunOptions(n_jobs=1, prune=True))
    assert (pruned.n_run, pruned.n_stale, pruned.n_dropped) == (0, 0, 1)  # negative control
    assert pruned.store_notes == ["dropped 1 runs no longer in the spec"]
    assert stale_runs(out) == []
    with h5py.File(out) as f:
        assert sorted(stored_ids(f)) == sorted(r.run_id for r in read_table(out))
        assert "stale" not in f


def test_a_results_file_written_before_stale_runs_reads_none(tmp_path):
    good = Path(__file__).resolve().parent / "bad_inputs" / "good.h5"
    assert stale_runs(good) == [] and store.inspect_output(good)["stale"] == []


@pytest.mark.parametrize("name", ["x.csv", "x", "x.h5.bak", "results.H5x"])
def test_an_output_that_is_not_h5_is_refused_and_nothing_written(tmp_path, name):
    out = tmp_path / "sub" / name
    with pytest.raises(ResultsError, match=r"must end in \.h5 or \.hdf5$") as exc:
        check_writable(out, "-o")
    assert str(exc.value).startswith(f"-o {out}: ")
    with pytest.raises(ResultsError, match=r"must end in \.h5 or \.hdf5$"):
        run_study(_spec(tmp_path, "750"), out, RunOptions(n_jobs=1))
    with pytest.raises(ResultsError, match=r"must end in \.h5 or \.hdf5$"):
        store.write_onset(out, {})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.yaml"]  # nothing written


def test_h5_and_hdf5_outputs_are_accepted(tmp_path):
    for name in ("a.h5", "b.hdf5", "C.HDF5"):  # negative control of the refusal above
        check_writable(tmp_path / name, "-o")
    s = run_study(_spec(tmp_path, "750"), tmp_path / "b.hdf5", RunOptions(n_jobs=1))
    assert s.n_run == 1 and (tmp_path / "b.hdf5").is_file()
