"""How the loky workers start (ehbench.study.loky_stream): forked from a fork server that
preloaded what a chunk needs (POSIX), or each a fresh interpreter with
EHBENCH_WORKER_START=loky; the results are bitwise those of one process either way
(tests/test_backends.py and tests/test_runner.py run -j 2 through the default)."""

from __future__ import annotations

import multiprocessing
import os
import sys

import pytest

from ehbench.study import loky_stream


def _origin() -> tuple[int, bool, str]:
    """In a worker: its parent's pid, whether numba's lowering registries were already
    loaded, and BLAS's thread setting."""
    return os.getppid(), "numba.np.arraymath" in sys.modules, os.environ.get("OMP_NUM_THREADS", "")


@pytest.mark.skipif(
    "forkserver" not in multiprocessing.get_all_start_methods(), reason="no fork server"
)
def test_workers_are_forked_from_a_preloaded_server():
    assert loky_stream._context() is not None
    executor = loky_stream._executor(2)
    ppid, preloaded, omp = executor.submit(_origin).result(timeout=120)
    assert ppid != os.getpid()  # a child of the fork server, not of this process
    assert preloaded and omp == "1"


def test_the_start_method_can_be_loky(monkeypatch):
    monkeypatch.setenv(loky_stream.START_ENV, "loky")
    assert loky_stream._context.__wrapped__() is None
    monkeypatch.setenv(loky_stream.START_ENV, "forkserver")
    ctx = loky_stream._context.__wrapped__()
    assert ctx is None or ctx.get_start_method() == "forkserver"


def test_a_script_without_a_main_guard_runs_on_two_workers(tmp_path):
    """The workers do not run the parent's main module (as loky's own do not): a script
    that starts a -j 2 study at its top level runs it once, not once more per worker."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = root / "experiments" / "smoke.yaml"
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from ehbench.study.runner import RunOptions, run_study\n"
        "from ehbench.study.spec import load_spec\n"
        f"s = run_study(load_spec({str(spec)!r}), {str(tmp_path / 'out.h5')!r}, "
        "RunOptions(n_jobs=2, force=True))\n"
        "print('ran', s.n_run, s.n_jobs)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(root))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          env=env, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-3:] == ["ran", "5", "2"], done.stdout
