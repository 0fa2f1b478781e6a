"""The mutation check: deliberate faults planted in a copy of the package are caught.

Each fault patches the source text of a copy of ``ehbench/`` in a temp dir (so the numba
kernels recompile: the kernel cache is keyed by the sources, ``ehbench.core.numba_cache``,
and ``NUMBA_CACHE_DIR`` points into the temp dir), then runs a chosen subset of the default
suite (:data:`SUBSET`) against the mutant in a subprocess; at least one test must fail per
fault. The unmodified copy runs first and must pass, so a caught fault means the tests see
the fault, not that the copy is broken.

Slow (marked ``slow``, deselected by default): each run recompiles the kernels (~10-20 s)
and then runs the whole subset (~5-10 s); about 2 minutes in all on 2 cores (measured
110-130 s for the unmodified copy and five faults).
``pytest -m slow tests/test_mutations.py`` or ``python benchmarks/run.py mutations`` (prints
the list of faults and the failing tests).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the default-suite tests run against each mutant, the quick catchers first
SUBSET = ("tests/test_oil_balance.py", "tests/test_physics.py", "tests/test_integrators.py")


@dataclass(frozen=True)
class Mutant:
    """A planted fault: ``old`` (exactly once in ``path``) replaced by ``new``."""

    name: str
    path: str
    old: str
    new: str


MUTANTS = (
    Mutant("port 1 coefficient +1 % in the rig's valve flow", "rig/model.py",
           "q1 = p[P_CV1] * sg(", "q1 = 1.01 * p[P_CV1] * sg("),
    Mutant("internal leakage sign in the rig", "rig/model.py",
           "qi = p[P_CL] * (pt - pb)", "qi = p[P_CL] * (pb - pt)"),
    Mutant("RK4 substep count (a tenth of sim.substeps)", "sim/simulate.py",
           "m.rk4_interval(x, prev[0], p, Ts, nsub, work)",
           "m.rk4_interval(x, prev[0], p, Ts, max(1, nsub // 10), work)"),
    Mutant("fractional delay split swapped", "sim/simulate.py",
           "m.rk4_interval(x, prev[1], p, delay * Ts, n1, work)",
           "m.rk4_interval(x, prev[1], p, (1.0 - delay) * Ts, n1, work)"),
    Mutant("sign of the leakage term in the NLC's f_F", "control/nlc.py",
           "+ beta * cp[M_CL] * (pt - pb) * (", "- beta * cp[M_CL] * (pt - pb) * ("),
)  # fmt: skip


class MutationError(RuntimeError):
    """A fault cannot be planted (its text is not in the source exactly once)."""


def plant(copy: Path, mutant: Mutant | None) -> None:
    """Write a fresh copy of ``ehbench/`` to ``copy``, with ``mutant`` applied."""
    if copy.exists():
        shutil.rmtree(copy)
    shutil.copytree(ROOT / "ehbench", copy, ignore=shutil.ignore_patterns("__pycache__"))
    if mutant is None:
        return
    target = copy / mutant.path
    text = target.read_text()
    if text.count(mutant.old) != 1:
        raise MutationError(
            f"{mutant.path}: {mutant.old!r} found {text.count(mutant.old)} times, expected once"
        )
    target.write_text(text.replace(mutant.old, mutant.new))


def run_subset(workdir: Path, subset: tuple[str, ...] = SUBSET) -> tuple[int, list[str], str]:
    """Run the subset against the package in ``workdir``; (exit code, failed tests, output)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(workdir)  # the copy only (cwd is workdir as well)
    env["NUMBA_CACHE_DIR"] = str(workdir / "numba_cache")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    where = subprocess.run(
        [sys.executable, "-c", "import ehbench; print(ehbench.__file__)"],
        cwd=workdir, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert Path(where.stdout.strip()).is_relative_to(workdir), where.stdout
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
           "-c", str(ROOT / "pyproject.toml"), "--rootdir", str(ROOT),
           *[str(ROOT / s) for s in subset]]  # fmt: skip
    done = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True)
    out = done.stdout + done.stderr
    failed = re.findall(r"^(?:FAILED|ERROR) \S*?(tests/\S+)", out, flags=re.M)
    return done.returncode, failed, out


def check(mutants: tuple[Mutant, ...] = MUTANTS, echo=print) -> dict[str, list[str]]:
    """Run the unmodified copy, then each mutant; fault name -> failing tests (printed)."""
    caught: dict[str, list[str]] = {}
    with tempfile.TemporaryDirectory(prefix="ehbench-mutants-") as tmp:
        work = Path(tmp)
        for mutant in (None, *mutants):
            start = time.perf_counter()
            plant(work / "ehbench", mutant)
            code, failed, out = run_subset(work)
            secs = time.perf_counter() - start
            if mutant is None:
                if code != 0:
                    raise AssertionError(f"the unmodified copy fails the subset:\n{out}")
                echo(f"unmodified copy: the subset passes ({secs:.0f} s)")
                continue
            caught[mutant.name] = failed
            status = "caught by:" if failed else f"NOT CAUGHT (exit {code})"
            echo(f"{mutant.name}: {status} ({secs:.0f} s)")
            for test in failed:
                echo(f"    {test}")
    return caught


@pytest.mark.slow
def test_every_planted_fault_fails_a_default_test():
    caught = check()
    assert [name for name, failed in caught.items() if not failed] == []
    assert list(caught) == [m.name for m in MUTANTS]


def test_every_fault_applies_to_the_current_source(tmp_path):
    """Quick (default suite): each fault's text is in today's source exactly once, so the
    slow check cannot silently plant nothing; a text that is absent is refused."""
    for mutant in MUTANTS:
        plant(tmp_path / "ehbench", mutant)
        assert mutant.new in (tmp_path / "ehbench" / mutant.path).read_text()
    bad = Mutant("absent", "rig/model.py", "no such text", "x")
    with pytest.raises(MutationError, match=r"rig/model\.py: 'no such text' found 0 times"):
        plant(tmp_path / "ehbench", bad)


def main() -> None:
    """The benchmark entry (benchmarks/bench_mutations.py): print the faults and catchers."""
    start = time.perf_counter()
    caught = check()
    missed = [name for name, failed in caught.items() if not failed]
    tail = f"; missed: {missed}" if missed else ""
    secs = time.perf_counter() - start
    print(f"{len(caught) - len(missed)} of {len(caught)} faults caught in {secs:.0f} s{tail}")
