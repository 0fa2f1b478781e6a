"""A big Monte Carlo study on this machine: throughput against the single-core kernel, memory
and bytes on disk, metrics-only and decimated traces.

The study: the paper rig under the nominal NLC, 3 kN pulse, short runs (0.3 s at 1 kHz, 10
RK4 substeps), a ``monte_carlo`` group of N cases sampling the rig's beta_e (normal) and
specimen stiffness (lognormal) and the controller's beta_e and Cv (uniform and truncated
normal factors). N is 2,000 by default; ``python benchmarks/bench_scale.py --full`` (or
``EHBENCH_SCALE_CASES=10000``) runs 10,000. Printed, not asserted:

- the single-core kernel throughput: ``evaluate(case)`` (simulate + metrics, what a worker
  runs per case) in this process over 300 of the study's cases after a warm-up [cases/s];
- for ``--traces none`` and ``--traces decimated`` (loky), and ``--traces none`` with
  ``--backend dask`` (a local cluster of two workers), ``ehbench run SPEC -j 2`` in a fresh
  process: the wall time end to end (interpreter, imports, expansion, worker start, runs,
  commits), the runner's wall (first dispatch to the last commit, as ``ehbench run``
  prints it), cases per second for both, against the target of 80 % of twice the
  single-core kernel throughput; bytes on disk (per run);
- peak memory: the largest sum of the resident sets of the ``ehbench run`` process and its
  workers (psutil, sampled every 50 ms), the parent's own peak, and
  ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` (the largest single descendant).

The figures depend on the machine's load: the load average is printed with them.
"""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))

DEFAULT_CASES = 2000
FULL_CASES = 10_000
DURATION_S = 0.3
KERNEL_SAMPLE = 300  #: cases timed in this process for the single-core kernel throughput
#: (traces, backend) of the timed runs; dask: a local cluster of 2 workers started by the run
RUNS = (("none", "loky"), ("decimated", "loky"), ("none", "dask"))
SPEC = """\
name: scale
rig: {{preset: paper}}
controller:
  kind: nlc
  k_o: 750 1/s
  model: {{beta_e: 850 MPa, Cv: 2.75 cm^3/(s*mA*MPa^0.5), C_L: 0.5 cm^3/(s*MPa)}}
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}}
sim: {{Ts: 1 ms, duration: {duration} s, substeps: 10}}
groups:
  mc:
    kind: monte_carlo
    n: {n}
    seed: 1
    metrics: [overshoot_pct, rise_time_s, peak_current_mA]
    sample:
      rig.actuator.beta_e: {{dist: normal, mean: 850 MPa, sd: 60 MPa}}
      rig.specimen.K_s: {{dist: lognormal, median: 5 MN/m, sigma: 0.2}}
      controller.model.beta_e: {{dist: uniform, low: 0.8, high: 1.2, scale: true}}
      controller.model.Cv:
        {{dist: truncated_normal, mean: 1.0, sd: 0.1, low: 0.8, high: 1.2, scale: true}}
"""


def kernel_throughput(spec_path: Path) -> float:
    """Single-core ``evaluate`` throughput over KERNEL_SAMPLE of the study's cases [1/s]."""
    from ehbench.sim.evaluate import evaluate
    from ehbench.study.groups import expand
    from ehbench.study.spec import load_spec

    cases = [c.case for c in expand(load_spec(spec_path))[:KERNEL_SAMPLE]]
    for c in cases[:20]:  # warm-up: numba cache loaded
        evaluate(c)
    t0 = time.perf_counter()
    for c in cases:
        evaluate(c)
    return len(cases) / (time.perf_counter() - t0)


class TreeMemory:
    """Peak resident set of a process and of its whole tree (sampled in a thread) [bytes]."""

    def __init__(self, pid: int, every_s: float = 0.05) -> None:
        import psutil

        self.proc = psutil.Process(pid)
        self.every_s = every_s
        self.peak_tree = self.peak_parent = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            try:
                parent = self.proc.memory_info().rss
                kids = sum(
                    c.memory_info().rss
                    for c in self.proc.children(recursive=True)
                    if c.is_running()
                )
            except psutil.Error:  # the process (or a worker) ended between two calls
                break
            self.peak_parent = max(self.peak_parent, parent)
            self.peak_tree = max(self.peak_tree, parent + kids)
            self._stop.wait(self.every_s)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


def run_once(
    spec_path: Path, out: Path, traces: str, n: int, backend: str = "loky"
) -> dict[str, float]:
    """``ehbench run`` in a fresh process: times, throughput, memory, bytes on disk."""
    exe = Path(sys.executable).with_name("ehbench")
    cmd = [str(exe), "run", str(spec_path), "-o", str(out), "-j", "2", "--traces", traces]
    cmd += ["--backend", backend]
    t0 = time.perf_counter()
    proc = subprocess.Popen([*cmd, "--force"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    mem = TreeMemory(proc.pid) if _have_psutil() else None
    _, err = proc.communicate()
    wall = time.perf_counter() - t0
    if mem is not None:
        mem.stop()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {proc.returncode}\n{err.decode()[-2000:]}")
    text = err.decode()
    match = re.search(r"wall ([0-9.]+) s, kernels ([0-9.]+) s", text)
    runner_wall, kernels = (float(match[1]), float(match[2])) if match else (float("nan"),) * 2
    size = out.stat().st_size
    return {
        "wall_s": wall,
        "runner_wall_s": runner_wall,
        "kernel_sum_s": kernels,
        "cases_per_s": n / wall,
        "runner_cases_per_s": n / runner_wall,
        "bytes": size,
        "bytes_per_run": size / n,
        "peak_tree_MB": mem.peak_tree / 1e6 if mem else float("nan"),
        "peak_parent_MB": mem.peak_parent / 1e6 if mem else float("nan"),
        "ru_maxrss_children_MB": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e3,
    }


def _have_psutil() -> bool:
    try:
        import psutil  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> dict[str, float]:
    """Run the benchmark (``--full``: 10,000 cases), print its figures and return them."""
    argv = argv or []
    n = int(
        os.environ.get("EHBENCH_SCALE_CASES", FULL_CASES if "--full" in argv else DEFAULT_CASES)
    )
    tmp = Path(tempfile.mkdtemp(prefix="ehbench-scale-"))
    spec_path = tmp / "scale.yaml"
    spec_path.write_text(SPEC.format(n=n, duration=DURATION_S))
    fig: dict[str, float] = {"cases": n, "load_avg": os.getloadavg()[0]}
    print(
        f"{n} Monte Carlo cases of {DURATION_S} s at 1 kHz; load average "
        f"{fig['load_avg']:.2f} on {os.cpu_count()} cpus"
    )
    k = kernel_throughput(spec_path)
    target = 0.8 * 2 * k
    fig.update(kernel_cases_per_s=k, target_cases_per_s=target)
    print(
        f"single-core kernel (evaluate): {k:.0f} cases/s ({1e3 / k:.2f} ms/case); "
        f"target at -j2: >= {target:.0f} cases/s (80 % of 2x)"
    )
    for traces, backend in RUNS:
        r = run_once(spec_path, tmp / f"scale_{traces}_{backend}.h5", traces, n, backend)
        fig.update({f"{backend}_{traces}_{key}": value for key, value in r.items()})
        print(
            f"{backend}, --traces {traces}: end to end {r['wall_s']:.2f} s = "
            f"{r['cases_per_s']:.0f} cases/s "
            f"({100 * r['cases_per_s'] / target:.0f} % of target); runner wall "
            f"{r['runner_wall_s']:.2f} s = {r['runner_cases_per_s']:.0f} cases/s "
            f"({100 * r['runner_cases_per_s'] / target:.0f} % of target; workers' kernel "
            f"{1e3 * r['kernel_sum_s'] / n:.2f} ms/case); "
            f"{r['bytes'] / 1e6:.1f} MB on disk ({r['bytes_per_run'] / 1e3:.2f} kB/run); "
            f"peak memory {r['peak_tree_MB']:.0f} MB (parent + workers), parent "
            f"{r['peak_parent_MB']:.0f} MB, largest child {r['ru_maxrss_children_MB']:.0f} MB"
        )
    return fig


if __name__ == "__main__":
    main(sys.argv[1:])
