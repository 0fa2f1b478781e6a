"""Study throughput: -j2 against -j1, the per-case overhead of scheduling and writing against
the kernel time, and bytes per run on disk.

The study is 200 cases of the robustness base (paper rig, NLC, 3 kN pulse, 1 s at 1 kHz,
10 RK4 substeps): a grid of 10 k_o values x 20 beta_e scale factors. Printed, not asserted:

- speed-up of -j2 over -j1, *cold* (``ehbench run`` in a fresh process: interpreter, imports,
  worker start and the numba cache load included; best of 2; also for the same grid of 5 s
  cases, where the pool's start is paid back) and *warm* (``run_study`` in
  this process, each mode run once before it is timed, so loky's reused workers are loaded;
  best of 3);
- overhead per case of the warm -j1 run: (wall - sum of kernel times) / sum of kernel times,
  where the kernel is ``evaluate(case)`` (simulate and metrics), split into compression,
  journal and progress in the parent, the commit (the HDF5 file written and renamed) and
  the rest (expansion is not included: it happens before the first case);
- -j2 efficiency: sum of kernel times / (2 x wall);
- bytes per run on disk at the defaults (core channels, float64), with --float32, with
  --channels all, with --traces decimated and with --traces none.

The figures depend on the machine's load: the load average is printed with them.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))

KO = [300, 400, 500, 600, 700, 750, 800, 900, 1000, 1100]
SCALES = [round(0.8 + 0.02 * j, 2) for j in range(20)]
SPEC = f"""\
name: bench
rig: {{preset: paper}}
controller:
  kind: nlc
  k_o: 750 1/s
  model: {{beta_e: 850 MPa, Cv: 2.75 cm^3/(s*mA*MPa^0.5), C_L: 0.5 cm^3/(s*MPa)}}
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.1 s, t_off: 0.6 s, T: 0.02 s}}
sim: {{Ts: 1 ms, duration: 1.0 s, substeps: 10}}
groups:
  grid:
    vary:
      controller.k_o: {KO}
      controller.model.beta_e: {{scale: {SCALES}}}
"""


def _cold(spec: Path, out: Path, jobs: int, repeat: int = 2) -> float:
    """Best wall time of ``ehbench run`` in a fresh process [s]."""
    exe = Path(sys.executable).with_name("ehbench")
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        cmd = [str(exe), "run", str(spec), "-o", str(out), "-j", str(jobs), "--force"]
        subprocess.run(cmd, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def _warm(spec_obj, out: Path, jobs: int, repeat: int = 3):
    """Best (wall [s], summary) of ``run_study`` after a warm-up run in this process."""
    from ehbench.study.runner import RunOptions, run_study

    opts = RunOptions(n_jobs=jobs, force=True)
    run_study(spec_obj, out, opts)  # warm-up: numba loaded, loky workers started
    best = (math.inf, None)
    for _ in range(repeat):
        t0 = time.perf_counter()
        s = run_study(spec_obj, out, opts)
        best = min(best, (time.perf_counter() - t0, s), key=lambda x: x[0])
    return best


def main() -> dict[str, float]:
    """Run the benchmark, print its figures and return them."""
    from ehbench.study.spec import load_spec

    tmp = Path(tempfile.mkdtemp(prefix="ehbench-bench-"))
    spec = tmp / "bench.yaml"
    spec.write_text(SPEC)
    spec_obj = load_spec(spec)
    n = len(KO) * len(SCALES)
    fig: dict[str, float] = {"cases": n, "load_avg": os.getloadavg()[0]}
    print(
        f"{n} cases, 1 s at 1 kHz each; load average {fig['load_avg']:.2f} on {os.cpu_count()} cpus"
    )

    fig["cold_j1_s"] = _cold(spec, tmp / "c1.h5", 1)
    fig["cold_j2_s"] = _cold(spec, tmp / "c2.h5", 2)
    print(
        f"cold (ehbench run, fresh process): -j1 {fig['cold_j1_s']:.2f} s, "
        f"-j2 {fig['cold_j2_s']:.2f} s, speed-up {fig['cold_j1_s'] / fig['cold_j2_s']:.2f}x"
    )

    long = tmp / "long.yaml"  # the same grid with 5 s cases: where a cold pool pays off
    long.write_text(SPEC.replace("duration: 1.0 s", "duration: 5.0 s"))
    fig["cold_long_j1_s"] = _cold(long, tmp / "l1.h5", 1, repeat=1)
    fig["cold_long_j2_s"] = _cold(long, tmp / "l2.h5", 2, repeat=1)
    print(
        f"cold, 5 s cases: -j1 {fig['cold_long_j1_s']:.2f} s, -j2 {fig['cold_long_j2_s']:.2f} s, "
        f"speed-up {fig['cold_long_j1_s'] / fig['cold_long_j2_s']:.2f}x"
    )

    w1, s1 = _warm(spec_obj, tmp / "w1.h5", 1)
    w2, s2 = _warm(spec_obj, tmp / "w2.h5", 2)
    fig.update(warm_j1_s=w1, warm_j2_s=w2, speedup=w1 / w2)
    print(
        f"warm (run_study, workers loaded): -j1 {w1:.2f} s, -j2 {w2:.2f} s, "
        f"speed-up {w1 / w2:.2f}x  (target >= 1.85x)"
    )

    fig.update(_overhead(s1, n, ""))
    fig["j2_efficiency_pct"] = 100 * s2.kernel_s / (2 * s2.wall_s)
    print(f"-j2: kernel sum / (2 x wall) = {fig['j2_efficiency_pct']:.0f} %")

    variants = {
        "float32": {"float32": True},
        "all_channels": {"channels": "all"},
        "decimated": {"mode": "decimated"},
        "none": {"mode": "none"},
    }
    fig["bytes_default"] = (tmp / "w1.h5").stat().st_size / n
    sizes = [f"default {fig['bytes_default'] / 1e3:.1f}"]
    for name, trace in variants.items():
        out = tmp / f"size_{name}.h5"
        s = _traced(spec_obj, out, trace)
        fig[f"bytes_{name}"] = out.stat().st_size / n
        sizes.append(f"{name} {fig[f'bytes_{name}'] / 1e3:.1f}")
        if name == "float32":
            fig.update(_overhead(s, n, "float32_"))
    print("kB per run: " + ", ".join(sizes) + "  (target < 100 kB at the defaults)")
    return fig


def _traced(spec_obj, out: Path, trace: dict):
    from ehbench.store import TraceOptions
    from ehbench.study.runner import RunOptions, run_study

    opts = RunOptions(n_jobs=1, force=True, traces=TraceOptions(**trace))
    run_study(spec_obj, out, opts)
    return run_study(spec_obj, out, opts)


def _overhead(s, n: int, prefix: str) -> dict[str, float]:
    """Per-case overhead of a -j1 run against its kernel time, printed and returned."""
    k = s.kernel_s
    other = s.wall_s - k - s.pack_s - s.parent_s - s.commit_s
    f = {
        "kernel_ms": 1e3 * k / n,
        "overhead_pct": 100 * (s.wall_s - k) / k,
        "pack_pct": 100 * s.pack_s / k,
        "parent_pct": 100 * s.parent_s / k,
        "commit_pct": 100 * s.commit_s / k,
        "other_pct": 100 * other / k,
    }
    print(
        f"{prefix.rstrip('_') or 'default'} traces: kernel {f['kernel_ms']:.2f} ms/case; "
        f"overhead of -j1 {f['overhead_pct']:.1f} % of the kernel time (target < 10 %): "
        f"compression {f['pack_pct']:.1f} %, journal + HDF5 writes {f['parent_pct']:.1f} %, "
        f"commit {f['commit_pct']:.1f} %, other {f['other_pct']:.1f} %"
    )
    return {prefix + key: value for key, value in f.items()}


if __name__ == "__main__":
    main()
