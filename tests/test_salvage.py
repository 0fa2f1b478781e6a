"""store.salvage (issue 16): from a damaged results file, every run that can still be read
goes into a new file, bit for bit, with its listing and provenance; what is lost is named;
the damaged file is never modified."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from ehbench import store
from ehbench.store import ResultsError, read_run, read_table, read_trajectory, salvage
from ehbench.study.runner import RunOptions, run_study
from ehbench.study.spec import load_spec

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
SPEC = """\
name: t
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.01 s, t_off: 0.03 s, T: 0.005 s}
sim: {Ts: 1 ms, duration: 0.04 s}
groups:
  ko:
    vary: {controller.k_o: [500, 750, 1000]}
"""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("salvage")
    (tmp / "t.yaml").write_text(SPEC)
    out = tmp / "r.h5"
    run_study(load_spec(tmp / "t.yaml"), out, RunOptions(n_jobs=1))
    return out


def _zero_trace_chunk(src: Path, dst: Path, run_id: str) -> None:
    """A copy of ``src`` with the first compressed trace chunk of one run zeroed."""
    shutil.copyfile(src, dst)
    with h5py.File(src, "r") as f:
        row = f["run_info"][f["run_info"]["run_id"] == run_id.encode()][0]
        d = f["traces"][row["traces"].decode()]
        info = d.id.get_chunk_info_by_coord((0, row["start"]))
    with open(dst, "r+b") as fh:
        fh.seek(info.byte_offset)
        fh.write(bytes(info.size))


def test_a_run_with_a_damaged_trace_is_lost_the_others_recovered_bitwise(results, tmp_path):
    records = read_table(results)
    victim = records[1].run_id
    damaged, out = tmp_path / "damaged.h5", tmp_path / "salvaged.h5"
    _zero_trace_chunk(results, damaged, victim)
    with pytest.raises(ResultsError, match="cannot read the traces"):  # the damage is real
        read_trajectory(damaged, victim)  # (no sidecar: nothing detects it before)
    before = _sha(damaged)
    report = salvage(damaged, out)
    assert _sha(damaged) == before  # never modified
    assert report.lost_runs == (victim,)
    assert sorted(report.recovered) == sorted(r.run_id for r in records if r.run_id != victim)
    assert report.lines()[0] == f"salvaged 2 runs of {damaged} into {out}; 1 runs lost"
    got = read_table(out)  # a results file the readers accept, its checksum sidecar written
    assert [r.label for r in got] == [r.label for r in records if r.run_id != victim]
    assert store.checksum.verify(out)
    for r in got:
        old = next(x for x in records if x.run_id == r.run_id)
        assert np.array_equal(list(r.metrics.values()), list(old.metrics.values()),
                              equal_nan=True)  # fmt: skip
        a, b = read_trajectory(out, r.run_id), read_trajectory(results, r.run_id)
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
        assert read_run(out, r.run_id)["status"] == read_run(results, r.run_id)["status"]
    prov = store.provenance(out)
    assert prov["spec_name"] == "t" and prov["salvaged_from"] == str(damaged)
    assert prov["sessions"][-1]["state"] == "salvaged"


def test_an_undamaged_file_salvages_whole(results, tmp_path):  # the negative control
    report = salvage(results, tmp_path / "s.h5")
    assert report.lost == () and len(report.recovered) == 3
    assert [r.run_id for r in read_table(tmp_path / "s.h5")] == [
        r.run_id for r in read_table(results)
    ]


@pytest.mark.parametrize("name", ["heap_signature.h5", "sum_heap_signature.h5",
                                  "heap_free_space.h5"])  # fmt: skip
def test_the_corpus_heap_damage_loses_root_attributes_not_runs(name, tmp_path):
    src = tmp_path / name
    shutil.copyfile(CORPUS / name, src)
    before = _sha(src)
    report = salvage(src, tmp_path / "s.h5")  # heap_free_space hangs libhdf5 if read as is
    assert _sha(src) == before and report.lost_runs == () and len(report.recovered) == 2
    assert any(what.startswith("root attribute") for what, _ in report.lost)
    good, got = read_table(CORPUS / "good.h5"), read_table(tmp_path / "s.h5")
    assert [r.run_id for r in got] == [r.run_id for r in good]
    for a, b in zip(got, good, strict=True):
        assert a.metrics.keys() == b.metrics.keys()
        assert np.array_equal(list(a.metrics.values()), list(b.metrics.values()), equal_nan=True)


def test_nothing_to_salvage_and_an_existing_output_are_refused(tmp_path):
    with pytest.raises(ResultsError, match=r"cannot read it as HDF5 .*; nothing to salvage$"):
        salvage(CORPUS / "superblock_zeroed.h5", tmp_path / "s.h5")
    assert not (tmp_path / "s.h5").exists()
    (tmp_path / "taken.h5").write_bytes(b"x")
    with pytest.raises(ResultsError, match=r"taken.h5: exists; give a new file"):
        salvage(CORPUS / "good.h5", tmp_path / "taken.h5")
    with pytest.raises(ResultsError, match=r"must end in \.h5 or \.hdf5"):
        salvage(CORPUS / "good.h5", tmp_path / "s.csv")
