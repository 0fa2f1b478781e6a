"""The first compile says so (issue 15): with an empty kernel cache the first simulate of a
process prints one line on stderr, once; a process that finds the cache filled prints
nothing. Run in child processes with an empty temporary NUMBA_CACHE_DIR (compiles: ~10 s);
their stderr is a pipe, so EHBENCH_COMPILE_NOTICE=1 asks for the line a terminal gets."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ehbench.core import numba_cache

GOOD = Path(__file__).resolve().parent / "bad_inputs" / "good.yaml"
CHILD = f"""
from ehbench.study.groups import expand
from ehbench.study.spec import load_spec
from ehbench.sim.simulate import simulate
case = expand(load_spec({str(GOOD)!r}))[0].case
simulate(case)
simulate(case)
print("simulated twice")
"""
BOUND_S = 300.0  # generous: a cold compile on a loaded 2-core machine took ~15 s


def _child(cache: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "EHBENCH_COMPILE_NOTICE": "1"}
    return subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                          text=True, timeout=BOUND_S, check=True)  # fmt: skip


def test_the_first_compile_prints_one_line_once_and_a_cached_run_none(tmp_path):
    cache = tmp_path / "numba"
    first = _child(cache)
    assert first.stdout == "simulated twice\n"
    assert first.stderr.splitlines().count(numba_cache.NOTICE) == 1, first.stderr
    second = _child(cache)  # the same cache, now filled: the negative control
    assert second.stdout == "simulated twice\n"
    assert numba_cache.NOTICE not in second.stderr, second.stderr


def test_silence_and_once_per_process(capsys, monkeypatch):
    monkeypatch.setenv("EHBENCH_COMPILE_NOTICE", "1")
    monkeypatch.setattr(numba_cache, "_said", False)
    numba_cache.announce_compile()
    numba_cache.announce_compile()
    assert capsys.readouterr().err == numba_cache.NOTICE + "\n"
    monkeypatch.setattr(numba_cache, "_said", False)
    numba_cache.silence()  # a worker
    numba_cache.announce_compile()
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(numba_cache, "_said", False)
    monkeypatch.setenv("EHBENCH_COMPILE_NOTICE", "0")
    numba_cache.announce_compile()
    monkeypatch.delenv("EHBENCH_COMPILE_NOTICE")
    monkeypatch.setattr(numba_cache, "_said", False)
    numba_cache.announce_compile()  # captured stderr is not a terminal
    assert capsys.readouterr().err == ""
