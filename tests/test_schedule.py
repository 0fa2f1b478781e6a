"""The automatic -j and the early start of the loky workers (ehbench.study.schedule,
ehbench.study.loky_stream): the rule is the start-up cost against the kernel time saved,
and a warm-up task loads the kernels in a worker without running a real case."""

from __future__ import annotations

from pathlib import Path

import joblib
import pytest

from ehbench.study import loky_stream, schedule
from ehbench.study.options import RunOptions
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "experiments" / "smoke.yaml"


def test_pays_is_the_start_up_against_the_kernel_time_saved():
    s = schedule.WORKER_START_S
    assert schedule.pays(2.01 * s, 2) and not schedule.pays(1.99 * s, 2)  # 2 cores: K > 2 S
    assert schedule.pays(1.6 * s, 4) and not schedule.pays(1.3 * s, 4)  # 4 cores: K > 4/3 S
    assert not schedule.pays(100.0, 1)  # one core: a pool never pays


def test_auto_jobs_use_every_core_for_the_robustness_study():
    cores = joblib.cpu_count()
    assert schedule.jobs_for(0, 50, 4.3) == (cores if cores > 1 else 1)  # make report's study
    assert schedule.jobs_for(0, 50, 0.5) == 1  # too short to pay for the workers' start
    assert schedule.jobs_for(3, 2, 100.0) == 2  # never more workers than cases
    assert schedule.jobs_for(-1, 50, 0.0) == cores


def test_warm_up_loads_the_kernels_on_a_short_copy_of_the_case():
    case = load_spec(SMOKE).base
    assert loky_stream.warm_up(case) is True
    assert loky_stream.warm_up(None) is False


@pytest.mark.skipif(joblib.cpu_count() < 2, reason="needs two cores for a pool")
def test_prestart_for_skips_a_serial_run_and_a_finished_output(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(loky_stream, "prestart", lambda n, case=None: calls.append(n) or [])
    spec = load_spec(SMOKE)
    out = tmp_path / "x.h5"
    loky_stream.prestart_for(spec, out, RunOptions(n_jobs=1))
    loky_stream.prestart_for(spec, out, RunOptions(n_jobs=2, backend="dask"))
    assert calls == []  # this process, or dask's workers: nothing to start
    loky_stream.prestart_for(spec, out, RunOptions(n_jobs=2))
    assert calls == [2]
