"""The fatigue study (experiments/fatigue.yaml): wall time of ``ehbench run -j 2`` in a fresh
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
        out = Path(tmp) / "fatigue.h5"
        wall, text = _timed(["run", str(SPEC), "-o", str(out), "-j", "2", "--quiet"])
        summary = [ln for ln in text.splitlines() if ln.startswith(("done", "wall"))]
        print(f"ehbench run experiments/fatigue.yaml -j 2: {wall:.1f} s wall (budget 30 s)")
        for line in summary:
            print(f"  {line}")
        wall, _ = _timed(["analyse", str(out)])
        print(f"ehbench analyse: {wall:.1f} s")
        wall, _ = _timed(["report", str(out), "-o", str(Path(tmp) / "report")])
        print(f"ehbench report: {wall:.1f} s")


if __name__ == "__main__":
    main()
