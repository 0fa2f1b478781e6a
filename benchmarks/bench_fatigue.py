"""The fatigue study (experiments/fatigue.yaml): wall time of ``ehbench run -j 2`` (and
``-j 0``, auto, which runs a study this short in one process) in a fresh
process (interpreter, imports, workers, numba cache load, the 327 runs and the analysis of
the frequency response and the cyclic runs that ``run`` stores after them), then of
``ehbench analyse`` and ``ehbench report`` on its file. The issue's budget is 30 s for the
run on 2 cores. Printed, not asserted; the load average is printed with it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
SPEC = ROOT / "experiments" / "fatigue.yaml"
EHBENCH = [sys.executable, "-c", "import sys; from ehbench.cli import main; sys.exit(main())"]


def _timed(args: list[str]) -> tuple[float, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    start = time.perf_counter()
    done = subprocess.run(EHBENCH + args, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"ehbench {' '.join(args)}: exit {done.returncode}: {done.stderr}")
    return wall, done.stdout + done.stderr


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        for jobs in ("2", "0"):  # both cores; auto (this process alone for short studies)
            out = Path(tmp) / f"fatigue-j{jobs}.h5"
            wall, text = _timed(["run", str(SPEC), "-o", str(out), "-j", jobs, "--quiet"])
            summary = [ln for ln in text.splitlines() if ln.startswith(("done", "wall"))]
            print(f"ehbench run experiments/fatigue.yaml -j {jobs}: {wall:.1f} s wall "
                  f"(budget 30 s)")  # fmt: skip
            for line in summary:
                print(f"  {line}")
        wall, _ = _timed(["analyse", str(out)])
        print(f"ehbench analyse: {wall:.1f} s")
        wall, _ = _timed(["report", str(out), "-o", str(Path(tmp) / "report")])
        print(f"ehbench report: {wall:.1f} s")


if __name__ == "__main__":
    main()
