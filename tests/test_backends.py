"""Backends (ehbench.study.backends): a dask cluster of two worker processes gives bitwise the
metrics and traces of loky for the same study (seeded sensor noise on, a Monte Carlo group
included), with a scheduler address and with the runner's own local cluster; option errors,
no scheduler and workers with other code are one-line errors. Without dask the module is
skipped; the dask-missing error is tests/test_no_dask.py, which runs either way."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from ehbench.store import provenance, read_table, read_trajectory
from ehbench.study import backends
from ehbench.study.backends import BackendError, DaskPool, check
from ehbench.study.runner import RunOptions, run_study
from ehbench.study.spec import load_spec

distributed = pytest.importorskip("distributed")

SPEC = """\
name: b
rig:
  preset: paper
  sensors: {p_noise: 20 kPa, x_noise: 1.0e-6 m, F_noise: 2 N}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.15 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.2 s}
groups:
  ko:
    vary: {controller.k_o: [500, 1000]}
  mc:
    kind: monte_carlo
    n: 6
    seed: 11
    sample:
      rig.actuator.beta_e: {dist: normal, mean: 850 MPa, sd: 60 MPa}
      controller.model.beta_e: {dist: uniform, low: 0.8, high: 1.2, scale: true}
"""


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded worker processes (the runner ships cases by pickle, as to a
    remote cluster); closed at the end of the module."""
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as c:
        yield c


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "b.yaml"
    path.write_text(SPEC)
    return load_spec(path)


@pytest.fixture(scope="module")
def loky(spec, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("loky") / "b.h5"
    s = run_study(spec, out, RunOptions(n_jobs=2, chunk_size=1))
    assert s.n_jobs == 2 and s.counts["ok"] == 8
    return out


def _metrics(out: Path) -> dict[str, np.ndarray]:
    return {r.run_id: np.array(list(r.metrics.values())) for r in read_table(out)}


def _assert_bitwise(a: Path, b: Path) -> None:
    ma, mb = _metrics(a), _metrics(b)
    assert ma.keys() == mb.keys() and len(ma) == 8
    for rid in ma:
        assert np.array_equal(ma[rid], mb[rid], equal_nan=True), rid
        ta, tb = read_trajectory(a, rid), read_trajectory(b, rid)
        assert all(np.array_equal(ta[k], tb[k]) for k in ta), rid


def test_dask_cluster_gives_bitwise_the_metrics_of_loky(spec, loky, cluster, tmp_path):
    out = tmp_path / "d.h5"
    opts = RunOptions(backend="dask", scheduler=cluster.scheduler_address, chunk_size=1)
    s = run_study(spec, out, opts)
    assert s.n_jobs == 2 and s.counts == {"ok": 8, "unstable": 0, "error": 0}
    _assert_bitwise(loky, out)
    session = provenance(out)["sessions"][-1]
    assert (session["backend"], session["scheduler"]) == ("dask", cluster.scheduler_address)


def test_a_local_cluster_without_an_address(spec, loky, tmp_path):
    out = tmp_path / "l.h5"
    s = run_study(spec, out, RunOptions(n_jobs=2, backend="dask"))
    assert s.n_jobs == 2 and s.counts["ok"] == 8
    _assert_bitwise(loky, out)


def test_workers_running_other_code_are_refused(cluster):
    pool = DaskPool(cluster.scheduler_address)
    try:
        pool.start()  # the same code: accepted
        assert pool.workers() == 2
        with pytest.raises(BackendError, match=r"^dask worker tcp://.* runs other ehbench code"):
            pool.check_code("0" * 16)
    finally:
        pool.close()


def test_no_scheduler_at_the_address_is_a_backend_error(monkeypatch, spec, tmp_path):
    monkeypatch.setattr(backends, "CONNECT_TIMEOUT_S", 0.5)
    opts = RunOptions(backend="dask", scheduler="tcp://127.0.0.1:9")
    with pytest.raises(BackendError, match=r"^--scheduler tcp://127\.0\.0\.1:9: no dask cluster"):
        run_study(spec, tmp_path / "x.h5", opts)


def test_option_errors():
    with pytest.raises(BackendError, match=r"^--backend 'ray': not one of loky, dask$"):
        check("ray")
    with pytest.raises(BackendError, match=r"^--scheduler tcp://h:1: needs --backend dask$"):
        check("loky", "tcp://h:1")
    check("dask", "tcp://h:1")  # dask is installed here


def _ctrl_c_scenario(tmp_path: Path, backend: str) -> None:
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) stops the parent,
    which commits and closes the cluster; the workers, started with SIGINT ignored, do not
    die under it (a dying worker left the parent waiting for its results). No traceback:
    the parent defers the signal while results stream in (raised from the handler, it
    landed in the distributed client's weakref callbacks in about half the runs), and the
    local cluster's workers log only CRITICAL (under load, one run in about twelve showed a
    worker's heartbeat CommClosedError traceback while the cluster closed)."""
    import os
    import signal
    import subprocess
    import time

    import psutil

    from ehbench.store import pending_runs

    tmp_path.mkdir(parents=True, exist_ok=True)
    spec = tmp_path / "c.yaml"
    spec.write_text(SPEC.replace("n: 6", "n: 400").replace("0.2 s}", "0.2 s, substeps: 200}"))
    out = tmp_path / "c.h5"
    exe = Path(sys.executable).with_name("ehbench")
    proc = subprocess.Popen(
        [str(exe), "run", str(spec), "-o", str(out), "--backend", backend, "-j", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    t0 = time.monotonic()
    while pending_runs(out) < 4:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < 60, "no results in 60 s"
        time.sleep(0.05)
    family = psutil.Process(proc.pid).children(recursive=True)
    assert len(family) >= 2  # the workers, at least
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err, err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    kept = {r.run_id for r in read_table(out)}
    assert len(kept) >= 4 and not (tmp_path / "c.h5.journal").exists()
    psutil.wait_procs(family, timeout=10)
    assert not [p for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


@pytest.mark.parametrize("backend", ["dask", "loky"])
def test_ctrl_c_on_a_local_dask_cluster_keeps_what_finished(tmp_path, backend):
    _ctrl_c_scenario(tmp_path, backend)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["dask", "loky"])
def test_ctrl_c_twenty_times_in_a_row(tmp_path, backend):
    """The same scenario 20 times: a flake of one run in a few would show here."""
    for k in range(20):
        _ctrl_c_scenario(tmp_path / f"run{k}", backend)
