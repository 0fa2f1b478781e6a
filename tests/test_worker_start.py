"""How the loky workers start (ehbench.study.loky_stream): forked from a fork server that
preloaded what a chunk needs when ``ehbench run`` owns the process (Linux), or each a fresh
interpreter (a library call, or EHBENCH_WORKER_START=loky); the results are bitwise those
of one process either way (tests/test_backends.py and tests/test_runner.py run -j 2 in
process, loky's start; tests/test_cli_run.py through the command)."""

from __future__ import annotations

import multiprocessing
import os
import sys

import pytest

from ehbench.study import loky_stream, worker_start


def _origin() -> tuple[int, bool, str]:
    """In a worker: its parent's pid, whether numba's lowering registries were already
    loaded, and BLAS's thread setting."""
    return os.getppid(), "numba.np.arraymath" in sys.modules, os.environ.get("OMP_NUM_THREADS", "")


@pytest.mark.skipif(
    "forkserver" not in multiprocessing.get_all_start_methods(), reason="no fork server"
)
def test_workers_are_forked_from_a_preloaded_server(monkeypatch):
    monkeypatch.setenv(worker_start.START_ENV, "forkserver")
    assert worker_start.context() is not None
    executor = loky_stream._executor(2)
    ppid, preloaded, omp = executor.submit(_origin).result(timeout=120)
    assert ppid != os.getpid()  # a child of the fork server, not of this process
    assert preloaded and omp == "1"


def test_the_start_method(monkeypatch):
    """Loky's own start for a library call, the fork server once the command owns the
    process (Linux), either one by the environment."""
    monkeypatch.delenv(worker_start.START_ENV, raising=False)
    monkeypatch.setitem(worker_start._owned, "process", False)
    assert worker_start.context() is None
    monkeypatch.setitem(worker_start._owned, "process", True)
    owned = worker_start.context()
    linux = sys.platform.startswith("linux")
    has = "forkserver" in multiprocessing.get_all_start_methods()
    assert (owned is not None) == (linux and has)
    monkeypatch.setenv(worker_start.START_ENV, "loky")
    assert worker_start.context() is None
    monkeypatch.setenv(worker_start.START_ENV, "forkserver")
    monkeypatch.setitem(worker_start._owned, "process", False)
    ctx = worker_start.context()
    assert (ctx is not None) == has and (ctx is None or ctx.get_start_method() == "forkserver")


USER_POOL = """
import multiprocessing, sys
def f(x):
    return x + 1
if __name__ == "__main__":
    from ehbench.study.runner import RunOptions, run_study
    from ehbench.study.spec import load_spec
    run_study(load_spec(sys.argv[1]), sys.argv[2], RunOptions(n_jobs=2, force=True))
    with multiprocessing.get_context("forkserver").Pool(1) as pool:  # the user's own pool
        print(pool.map(f, [1]))
"""


@pytest.mark.skipif(
    "forkserver" not in multiprocessing.get_all_start_methods(), reason="no fork server"
)
def test_a_library_run_leaves_the_processs_fork_server_alone(tmp_path):
    """run_study -j 2 from a script does not set up multiprocessing's fork server (one per
    process): the script's own forkserver pool then runs a function of its __main__ (with
    ehbench's preload it could not find it, and hung)."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    script = tmp_path / "user.py"
    script.write_text(USER_POOL)
    env = {k: v for k, v in os.environ.items() if k != worker_start.START_ENV}
    env["PYTHONPATH"] = str(root)
    done = subprocess.run(
        [sys.executable, str(script), str(root / "experiments" / "smoke.yaml"),
         str(tmp_path / "out.h5")],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "[2]"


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


def test_a_kill_with_tasks_loky_has_not_queued_leaves_no_thread_traceback(monkeypatch):
    """loky's manager thread, on a kill-shutdown, drops the pending work items and then
    looks up the work ids still in its queue among them: a KeyError in the thread (a
    traceback at exit, as after an early Ctrl-C). With more tasks submitted than its call
    queue holds, ids are certainly waiting; loky_stream.kill takes them out first."""
    import threading
    import time

    from joblib.externals.loky import ProcessPoolExecutor

    errors: list[BaseException] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: errors.append(args.exc_value))
    executor = ProcessPoolExecutor(max_workers=2)
    executor.submit(time.sleep, 0.01).result()  # the workers are up
    futures = [executor.submit(time.sleep, 0.3) for _ in range(20)]
    time.sleep(0.05)
    assert not executor._work_ids.empty()  # the race's condition holds: ids not yet moved
    loky_stream.kill(executor)
    time.sleep(0.1)  # the manager thread has ended (joined by the shutdown) or raised
    assert errors == []
    assert all(f.done() for f in futures)


def test_kill_shuts_down_even_when_the_queue_it_drains_is_not_what_it_expects():
    """loky's work-id queue is a private attribute: if another loky version has one of
    another kind, kill still kills (and raises nothing of its own)."""

    class Odd:
        def get(self, **_):
            raise TypeError("not a queue.Queue")

    class Executor:
        _work_ids = Odd()
        stopped = None

        def shutdown(self, wait, kill_workers):
            self.stopped = (wait, kill_workers)

    ex = Executor()
    loky_stream.kill(ex)
    assert ex.stopped == (True, True)
