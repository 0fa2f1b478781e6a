"""The figures of "both cores by default, the store and scheduler out of the kernel's way"
in one run, each beside its target. Printed, not asserted:

- kernel: ``simulate(case)`` of the 200-case study's base (paper rig, NLC, 1 s at 1 kHz,
  10 RK4 substeps) in this process, best of 20 [ms per simulated second];
- ``-j 2`` / ``-j 1`` speed-up on the 200 cases of ``bench_study``: *cold* (``ehbench run``
  in a fresh process: interpreter, imports, worker start and numba cache load included) and
  *warm* (``run_study`` in this process after a warm-up, loky's workers loaded), in
  PAIRS adjacent (-j 1, -j 2) pairs whose order alternates: the median of the pairs' ratios
  (the statistic a target is judged on: docs/performance.md, "Which statistic") and the
  best-of ratio (targets >= 1.6x cold, >= 1.85x warm);
- store overhead of the warm -j 1 run at the defaults (traces kept): compression in the
  worker + journal and HDF5 writes in the parent + commits, as % of the summed kernel time
  (target <= 10 %);
- 10,000 Monte Carlo cases of ``bench_scale`` (0.3 s each), metrics only (``--traces
  none``), ``ehbench run -j 2`` in a fresh process: cases/s end to end and as % of twice the
  single-core ``evaluate`` throughput, measured before and after the run and averaged
  (target >= 90 %);
- what two cores give the kernel alone, P: the throughput of two forked processes
  simulating the base case at once over that of one, 2 x REPEAT pairs: median and best-of,
  and the range of each throughput over the pairs (no scheduler, store or parent process;
  2.0 on two free cores; on a virtual machine whose two vCPUs share a physical core, or a
  busy host, less): no -j 2 of kernel-bound work can beat the P of the same seconds (this
  host's P moves within seconds: docs/performance.md);
  the warm ratio's ceiling is warm_j1 / (C2 + (warm_j1 - C1) / P), everything of the
  -j 1 run but its final commit C1 sped up by P and the -j 2 run's final commit C2 (after
  its last result, both workers idle) added; beside it, the same for the whole of a
  worker's case (``run_case``: simulation, metrics, verdict, compressed traces), to tell
  the cores' share of a shortfall from the scheduler's;
- the scheduler alone: the 200 cases' chunks (the runner's sizes) in this process and on
  two loky workers through ``loky_stream`` (the runner's window), nothing expanded,
  journalled or stored, in PAIRS pairs (median and best-of): what is left of P once tasks go
  to worker processes and back; a warm -j 2 run does all that and more and commits after
  its last result, so it takes at least bare_j2 + C2: the warm ratio of this scheduler
  with a final commit cannot exceed warm_j1 / (bare_j2 + C2);
- the ceilings of the cold ratio and the Monte Carlo share, from P and the fixed cost F of
  ``ehbench run`` (a fresh process running a one-case spec of the same base at ``-j 1``:
  interpreter, imports, spec, numba cache load, one case, the file written): a ``-j 2``
  whose workers started for free and sped everything that grows with the cases up by P
  would take F + (cold -j1 - F) / P, so the cold ratio cannot exceed cold_j1 / that; and a
  Monte Carlo run that pays F once cannot exceed N / (P k) / (F + N / (P k)) x P / 2 of
  twice the single-core throughput k (each ceiling is also printed for P = 2);
- the parent's peak resident memory while the Monte Carlo spec's cases are expanded, at
  1e4 and 1e6 cases (a fresh process streams ``iter_expand``; for 1e6 the design is drawn
  whole and the first EXPAND_BUILT cases are built, the generator holding one at a time:
  ``EHBENCH_EXPAND_ALL=1`` builds all 1e6, about ten minutes); target: within 50 MB.

``EHBENCH_SPEED_REPEAT`` (default 3) sets the repeats (and the least number of pairs). Every
ceiling is computed from P's median (the statistic of the ratios it bounds); the Monte Carlo
one is printed from P's best-of too. The load average is printed: on a shared machine the
speed-ups are those of the cores this process actually got.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
sys.path.insert(0, str(HERE))

import bench_scale  # noqa: E402 - the Monte Carlo spec and its fresh-process runner
import bench_study  # noqa: E402 - the 200-case spec and its cold / warm runners

REPEAT = int(os.environ.get("EHBENCH_SPEED_REPEAT", "3"))
#: adjacent (-j 1, -j 2) pairs of the cold and the warm runs and of the scheduler alone (even
#: counts: each order of the two runs comes as often)
PAIRS = {"cold": max(REPEAT, 6), "warm": max(REPEAT, 10), "bare": max(REPEAT, 10)}
MC_CASES = 10_000
EXPAND_SIZES = (10_000, 1_000_000)
EXPAND_BUILT = 20_000  #: cases built of the 1e6 expansion (all with EHBENCH_EXPAND_ALL=1)
TARGETS = {"cold": 1.6, "warm": 1.85, "store_pct": 10.0, "mc_pct": 90.0, "mem_MB": 50.0}

EXPAND_SCRIPT = """
import json, sys, time
try:
    from ehbench.study.groups import iter_expand
except ImportError:  # the code before streaming expansion (a before/after comparison)
    from ehbench.study.groups import expand as iter_expand
from ehbench.study.spec import load_spec
import scipy.stats, scipy.special  # imported before the baseline: not the expansion's
spec = load_spec(sys.argv[1], max_cases=10**8)
limit = int(sys.argv[2])
def status(key):
    return int(open("/proc/self/status").read().split(key + ":")[1].split()[0]) * 1024
before = status("VmRSS")
try:  # Linux: reset the peak (VmHWM) to the current resident set, imports and spec done
    open("/proc/self/clear_refs", "w").write("5")
except OSError:
    pass
t0 = time.perf_counter()
k = 0
for case in iter_expand(spec):
    k += 1
    if k >= limit:
        break
dt = time.perf_counter() - t0
peak = status("VmHWM")
print(json.dumps({"built": k, "s": dt, "before": before, "peak": peak}))
"""


def kernel_ms_per_sim_s(spec_path: Path) -> float:
    """Best of 20 ``simulate`` of the study's base case [ms per simulated second]."""
    from ehbench.sim.simulate import simulate
    from ehbench.study.spec import load_spec

    case = load_spec(spec_path).base
    simulate(case)  # numba loaded
    best = math.inf
    for _ in range(20):
        t0 = time.perf_counter()
        simulate(case)
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best / case.sim.duration


PAIR_SIMS = 150  #: simulations of the base case per process in a trial of kernel_pair
PAIR_TIMEOUT_S = 120  #: longest wait for a trial's process [s]


def _pair_worker(case: object, sims: int, barrier: object, out: object, whole: bool) -> None:
    """In a forked process: ``sims`` simulations of ``case`` after the barrier (``whole``:
    the whole of a run's case in a worker, ``run_case``: simulation, metrics, verdict and
    compressed traces); puts (start, end) [perf_counter s, one clock for the machine]."""
    from ehbench.sim.simulate import simulate
    from ehbench.store import TraceOptions
    from ehbench.study.runner import run_case

    traces = TraceOptions()

    def one() -> None:
        if whole:
            run_case("pair", case, traces)  # type: ignore[arg-type]
        else:
            simulate(case)  # type: ignore[arg-type]

    one()
    barrier.wait()  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    for _ in range(sims):
        one()
    out.put((t0, time.perf_counter()))  # type: ignore[attr-defined]


def _pair_trial(case: object, n: int, whole: bool = False) -> float:
    """Kernel throughput of ``n`` processes simulating at once [simulations per s]: n x
    PAIR_SIMS over the span from the first start to the last end (``whole``: see
    :func:`_pair_worker`)."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")  # the kernels compiled here come along
    barrier, out = ctx.Barrier(n), ctx.Queue()
    procs = [ctx.Process(target=_pair_worker, args=(case, PAIR_SIMS, barrier, out, whole))
             for _ in range(n)]  # fmt: skip
    for p in procs:
        p.start()
    try:  # a child that died never puts its span: an error, not a hang
        spans = [out.get(timeout=PAIR_TIMEOUT_S) for _ in procs]
    finally:
        for p in procs:
            p.join(timeout=PAIR_TIMEOUT_S)
    return n * PAIR_SIMS / (max(e for _, e in spans) - min(s for s, _ in spans))


def kernel_pair(spec_path: Path) -> dict[str, float]:
    """What two cores give the kernel alone: the throughput of two processes simulating
    the base case at once over that of one, in 2 x REPEAT trials whose order alternates:
    the median of the trials' ratios and the best-of ratio, and the range of each
    throughput over the trials [simulations per s]: how far each swings on this host. No
    scheduler, store or parent in the way: the ceiling of every -j2/-j1 ratio of
    kernel-bound work on this machine (2.0 on two free cores)."""
    import multiprocessing

    from ehbench.study.spec import load_spec

    if "fork" not in multiprocessing.get_all_start_methods():
        return dict.fromkeys(("pair_ratio", "pair_ratio_median", "pair_case_ratio_median",
                              "pair_one_min", "pair_one_max", "pair_two_min",
                              "pair_two_max"), math.nan)  # fmt: skip
    case = load_spec(spec_path).base
    rates: dict[int, list[float]] = {1: [], 2: []}
    ratios, whole = [], []
    for k in range(2 * REPEAT):
        order = (1, 2) if k % 2 == 0 else (2, 1)
        rate = {n: _pair_trial(case, n) for n in order}
        rates[1].append(rate[1])
        rates[2].append(rate[2])
        ratios.append(rate[2] / rate[1])
        rate = {n: _pair_trial(case, n, whole=True) for n in order}
        whole.append(rate[2] / rate[1])
    return {"pair_ratio": max(rates[2]) / max(rates[1]),
            "pair_ratio_median": statistics.median(ratios),
            "pair_case_ratio_median": statistics.median(whole),
            "pair_one_min": min(rates[1]), "pair_one_max": max(rates[1]),
            "pair_two_min": min(rates[2]), "pair_two_max": max(rates[2])}  # fmt: skip


def scheduler_alone(spec: object) -> dict[str, float]:
    """The 200 cases' chunks (the runner's sizes for -j 2) in this process and on two loky
    workers (``loky_stream``: the runner's window), nothing expanded, journalled or stored:
    what the scheduler alone gets from two cores, in PAIRS["bare"] rounds (:func:`_paired`)."""
    from ehbench.store import TraceOptions
    from ehbench.study.groups import expand
    from ehbench.study.loky_stream import loky_stream
    from ehbench.study.runner import run_chunk
    from ehbench.study.schedule import chunk_sizes, resolve_chunk, split

    items = [(c.run_id, c.case) for c in expand(spec)]  # type: ignore[arg-type]
    largest = resolve_chunk(0, [c for _, c in items], 2)
    chunks = split(items, chunk_sizes(len(items), largest, 2, False))
    traces = TraceOptions()
    for _ in loky_stream(run_chunk, ((c, traces, True) for c in chunks[:2]), 2):
        pass  # the workers started and loaded

    def one() -> None:
        for chunk in chunks:
            run_chunk(chunk, traces)

    def two() -> None:
        for _ in loky_stream(run_chunk, ((c, traces, True) for c in chunks), 2):
            pass

    b1, b2, med = _paired(one, two, PAIRS["bare"])
    return {"bare_j1_s": b1, "bare_j2_s": b2, "bare_speedup": b1 / b2, "bare_speedup_median": med}


def _rounds(runs: list[Callable[[], object]], n: int) -> list[list[float]]:
    """Walls [s] of ``n`` rounds of the runs back to back, the order reversed every other
    round (a drift of the machine's speed then weighs on every run alike): ``walls[i][k]``
    of run i in round k."""
    walls: list[list[float]] = [[] for _ in runs]
    for k in range(n):
        order = range(len(runs)) if k % 2 == 0 else reversed(range(len(runs)))
        for i in order:
            t0 = time.perf_counter()
            runs[i]()
            walls[i].append(time.perf_counter() - t0)
    return walls


def _paired(
    one: Callable[[], object], two: Callable[[], object], n: int
) -> tuple[float, float, float]:
    """``n`` rounds of ``one()`` and ``two()`` (:func:`_rounds`): (best of one [s], best of
    two [s], median of the rounds' ratios one / two)."""
    w1, w2 = _rounds([one, two], n)
    return min(w1), min(w2), statistics.median(a / b for a, b in zip(w1, w2, strict=True))


def speedups(spec_path: Path, tmp: Path, pair: float) -> dict[str, float]:
    """Cold and warm -j1 / -j2 walls in rounds (:func:`_rounds`): the median of the rounds'
    ratios and the best-of ratio, and each ratio's ceiling from the same rounds' walls and
    ``pair`` (P); the cold rounds also run the one-case spec (F); the best warm -j1 run's
    store overhead."""
    from ehbench.study.runner import RunOptions, run_study
    from ehbench.study.spec import load_spec

    spec = load_spec(spec_path)
    one_case = one_case_spec(bench_study.SPEC, "bench", tmp)
    c1, c2, f = _rounds(
        [
            lambda: bench_study._cold(spec_path, tmp / "c1.h5", 1, repeat=1),
            lambda: bench_study._cold(spec_path, tmp / "c2.h5", 2, repeat=1),
            lambda: bench_study._cold(one_case, tmp / "one_bench.h5", 1, repeat=1),
        ],
        PAIRS["cold"],
    )
    warm: dict[int, list[tuple[float, Any]]] = {1: [], 2: []}
    for j in (1, 2):  # warm-ups: numba loaded here, loky's workers started
        run_study(spec, tmp / f"w{j}.h5", RunOptions(n_jobs=j, force=True))

    def warm_run(j: int) -> None:
        t0 = time.perf_counter()
        s = run_study(spec, tmp / f"w{j}.h5", RunOptions(n_jobs=j, force=True))
        warm[j].append((time.perf_counter() - t0, s))

    _rounds([lambda: warm_run(1), lambda: warm_run(2)], PAIRS["warm"])
    w1, w2 = warm[1], warm[2]
    best1, best2 = min(w1, key=lambda x: x[0]), min(w2, key=lambda x: x[0])
    s1 = best1[1]
    store = s1.pack_s + s1.parent_s + s1.commit_s
    med = statistics.median
    rounds = list(zip(w1, w2, strict=True))
    return {
        **scheduler_alone(spec),
        "cold_j1_s": min(c1), "cold_j2_s": min(c2), "cold_speedup": min(c1) / min(c2),
        "cold_speedup_median": med(a / b for a, b in zip(c1, c2, strict=True)),
        "fixed_s": min(f),
        "cold_ceiling": med(_cold_ceiling(a, b, pair) for a, b in zip(c1, f, strict=True)),
        "cold_ceiling_free": med(_cold_ceiling(a, b, 2.0) for a, b in zip(c1, f, strict=True)),
        "warm_j1_s": best1[0], "warm_j2_s": best2[0], "warm_speedup": best1[0] / best2[0],
        "warm_speedup_median": med(a[0] / b[0] for a, b in rounds),
        "warm_ceiling": med(_warm_ceiling(a[0], a[1].commit_s, b[1].commit_s, pair)
                            for a, b in rounds),
        "warm_j1_commit_s": s1.commit_s, "warm_j2_commit_s": best2[1].commit_s,
        "store_pct": 100 * store / s1.kernel_s,
        "pack_pct": 100 * s1.pack_s / s1.kernel_s,
        "parent_pct": 100 * s1.parent_s / s1.kernel_s,
        "commit_pct": 100 * s1.commit_s / s1.kernel_s,
    }  # fmt: skip


ONE_CASE = {"bench": ("      controller.k_o:", "      controller.k_o: [750]\n"),
            "scale": ("    n: ", "    n: 1\n")}  # fmt: skip


def one_case_spec(spec_text: str, name: str, tmp: Path) -> Path:
    """A one-case version of the spec (the first line starting with ONE_CASE[name][0]
    replaced, the rest of a grid's axes dropped), written into ``tmp``."""
    key, line = ONE_CASE[name]
    lines = spec_text.splitlines(keepends=True)
    k = next(i for i, s in enumerate(lines) if s.startswith(key))
    lines[k] = line
    if name == "bench":  # the grid's other axis goes too
        del lines[k + 1 :]
    path = tmp / f"one_{name}.yaml"
    path.write_text("".join(lines))
    return path


def fixed_cost_s(spec_text: str, name: str, tmp: Path) -> float:
    """Best wall of ``ehbench run -j 1`` in a fresh process on a one-case version of the
    spec (:func:`one_case_spec`): what a run costs whatever its number of cases [s]."""
    path = one_case_spec(spec_text, name, tmp)
    best = math.inf
    for _ in range(REPEAT):
        best = min(best, bench_study._cold(path, tmp / f"one_{name}.h5", 1, repeat=1))
    return best


def monte_carlo(tmp: Path) -> dict[str, float]:
    """10k Monte Carlo cases, metrics only, -j 2 end to end against 2x single core k: k
    measured right before and right after the run and averaged over the time it takes
    (the harmonic mean of the two rates), so that k spans the run's minute as the run does:
    a steady drift is followed, a dip between the two is only averaged (once measured
    before only, k read 423 against 643-728 cases/s in the runs around it, and the share
    103 %)."""
    spec_path = tmp / "mc.yaml"
    spec_path.write_text(bench_scale.SPEC.format(n=MC_CASES, duration=bench_scale.DURATION_S))
    k_before = bench_scale.kernel_throughput(spec_path)
    r = bench_scale.run_once(spec_path, tmp / "mc.h5", "none", MC_CASES)
    k_after = bench_scale.kernel_throughput(spec_path)
    k = 2 / (1 / k_before + 1 / k_after)
    return {
        "mc_kernel_cases_per_s": k,
        "mc_kernel_before": k_before,
        "mc_kernel_after": k_after,
        "mc_cases_per_s": r["cases_per_s"],
        "mc_pct": 100 * r["cases_per_s"] / (2 * k),
        "mc_runner_pct": 100 * r["runner_cases_per_s"] / (2 * k),
        "mc_peak_parent_MB": r["peak_parent_MB"],
        "mc_fixed_s": fixed_cost_s(spec_path.read_text(), "scale", tmp),
    }


def _mc_ceiling(fixed: float, n: int, k: float, pair: float) -> float:
    """The Monte Carlo share's ceiling [%]: n cases at pair x k per s after a fixed cost,
    as % of 2 k."""
    return 100 * n / (2 * k * (fixed + n / (pair * k)))


def _warm_ceiling(j1: float, c1: float, c2: float, pair: float) -> float:
    """The warm ratio's ceiling: everything of the -j 1 run (wall ``j1``) but its final
    commit ``c1`` sped up by ``pair``, the -j 2 run's own final commit ``c2`` (after its
    last result: both workers idle) added."""
    return j1 / (c2 + (j1 - c1) / pair)


def _cold_ceiling(cold_j1: float, fixed: float, pair: float) -> float:
    """The cold ratio's ceiling: workers free, everything past the fixed cost sped up by
    ``pair``."""
    return cold_j1 / (fixed + (cold_j1 - fixed) / pair)


def expansion_memory(tmp: Path) -> dict[str, float]:
    """Peak RSS of a fresh process streaming the expansion, per size [MB]."""
    out: dict[str, float] = {}
    script = tmp / "expand.py"
    script.write_text(EXPAND_SCRIPT)
    env = dict(os.environ, PYTHONPATH=os.environ.get("PYTHONPATH") or str(ROOT))
    for n in EXPAND_SIZES:
        path = tmp / f"expand_{n}.yaml"
        path.write_text(bench_scale.SPEC.format(n=n, duration=bench_scale.DURATION_S))
        limit = n if os.environ.get("EHBENCH_EXPAND_ALL") == "1" else min(n, EXPAND_BUILT)
        done = subprocess.run([sys.executable, str(script), str(path), str(limit)],
                              capture_output=True, text=True, env=env, check=True)  # fmt: skip
        r = json.loads(done.stdout.strip().splitlines()[-1])
        out[f"expand_{n}_built"] = r["built"]
        out[f"expand_{n}_ms_per_case"] = 1e3 * r["s"] / r["built"]
        out[f"expand_{n}_peak_MB"] = r["peak"] / 1e6
        out[f"expand_{n}_growth_MB"] = (r["peak"] - r["before"]) / 1e6
    return out


def main() -> dict[str, float]:
    """Run the benchmark, print its figures beside their targets and return them."""
    tmp = Path(tempfile.mkdtemp(prefix="ehbench-speed-"))
    spec_path = tmp / "bench.yaml"
    spec_path.write_text(bench_study.SPEC)
    t = TARGETS
    fig: dict[str, float] = {"load_before": os.getloadavg()[0]}
    print(
        f"load average {fig['load_before']:.2f} on {os.cpu_count()} cpus; ratios: the median "
        "over adjacent -j1/-j2 pairs (order alternating; the statistic a target is judged "
        "on, docs/performance.md), then the best-of ratio"
    )
    fig["kernel_ms_per_sim_s"] = kernel_ms_per_sim_s(spec_path)
    print(f"kernel: {fig['kernel_ms_per_sim_s']:.2f} ms per simulated second", flush=True)
    fig.update(kernel_pair(spec_path))
    pair, pair_med = fig["pair_ratio"], fig["pair_ratio_median"]
    print(
        f"kernel alone in two processes at once: {pair_med:.2f}x the throughput of one "
        f"({2 * REPEAT} pairs; best-of {pair:.2f}x; 2.00x on two free cores): P, the ceiling "
        "of the -j2/-j1 ratios below; the whole case of a worker (simulation, metrics, verdict, "
        f"compressed traces) alone in two processes: {fig['pair_case_ratio_median']:.2f}x; "
        f"simulations per s over the trials: one process {fig['pair_one_min']:.0f}-"
        f"{fig['pair_one_max']:.0f}, two at once {fig['pair_two_min']:.0f}-"
        f"{fig['pair_two_max']:.0f} in all",
        flush=True,
    )
    fig.update(speedups(spec_path, tmp, pair_med))
    # -j 2 does what the scheduler alone does and more, and commits after its last result
    fig["warm_ceiling_scheduler"] = fig["warm_j1_s"] / (fig["bare_j2_s"] + fig["warm_j2_commit_s"])
    print(
        f"-j2/-j1 on 200 cases, cold: {fig['cold_speedup_median']:.2f}x ({PAIRS['cold']} pairs; "
        f"best-of {fig['cold_speedup']:.2f}x, {fig['cold_j1_s']:.2f} s / {fig['cold_j2_s']:.2f} "
        f"s); target >= {t['cold']}x; ceiling {fig['cold_ceiling']:.2f}x from P and the fixed "
        f"cost F of a one-case run, run in each round (best F {fig['fixed_s']:.2f} s; "
        f"{fig['cold_ceiling_free']:.2f}x at P = 2)\n"
        f"-j2/-j1 on 200 cases, warm: {fig['warm_speedup_median']:.2f}x ({PAIRS['warm']} pairs; "
        f"best-of {fig['warm_speedup']:.2f}x, {fig['warm_j1_s']:.2f} s / {fig['warm_j2_s']:.2f} "
        f"s); target >= {t['warm']}x; ceiling {fig['warm_ceiling']:.2f}x (median over the "
        f"rounds) from P and the final commits, {fig['warm_j2_commit_s'] * 1e3:.0f} ms in the "
        "best -j 2 run\n"
        f"the scheduler alone, nothing stored: {fig['bare_speedup_median']:.2f}x "
        f"({PAIRS['bare']} pairs; best-of {fig['bare_speedup']:.2f}x, {fig['bare_j1_s']:.2f} s "
        f"/ {fig['bare_j2_s']:.2f} s), so a warm run with a final commit at most "
        f"{fig['warm_ceiling_scheduler']:.2f}x (best-of walls) with this scheduler\n"
        f"store overhead, -j1, traces kept (defaults): {fig['store_pct']:.1f} % of the kernel "
        f"time (compression {fig['pack_pct']:.1f} %, journal + HDF5 writes "
        f"{fig['parent_pct']:.1f} %, commits {fig['commit_pct']:.1f} %; target <= "
        f"{t['store_pct']:g} %)",
        flush=True,
    )
    fig.update(monte_carlo(tmp))
    k, fmc = fig["mc_kernel_cases_per_s"], fig["mc_fixed_s"]
    fig["mc_ceiling_pct"] = _mc_ceiling(fmc, MC_CASES, k, pair_med)
    fig["mc_ceiling_best_pct"] = _mc_ceiling(fmc, MC_CASES, k, pair)
    fig["mc_ceiling_free_pct"] = _mc_ceiling(fmc, MC_CASES, k, 2.0)
    print(
        f"10k Monte Carlo, metrics only, -j2 end to end: {fig['mc_cases_per_s']:.0f} cases/s "
        f"= {fig['mc_pct']:.0f} % of 2 x {k:.0f} (single core, {fig['mc_kernel_before']:.0f} "
        f"before and {fig['mc_kernel_after']:.0f} after the run; runner's own wall "
        f"{fig['mc_runner_pct']:.0f} %; target >= {t['mc_pct']:g} %; ceiling "
        f"{fig['mc_ceiling_pct']:.0f} % from P and the {fmc:.2f} s fixed cost of a one-case "
        f"run, {fig['mc_ceiling_best_pct']:.0f} % from P's best-of, "
        f"{fig['mc_ceiling_free_pct']:.0f} % at P = 2)",
        flush=True,
    )
    fig.update(expansion_memory(tmp))
    lo, hi = EXPAND_SIZES
    grow = fig[f"expand_{hi}_peak_MB"] - fig[f"expand_{lo}_peak_MB"]
    fig["expand_growth_MB"] = grow
    print(
        f"parent peak memory, expansion only: {fig[f'expand_{lo}_peak_MB']:.0f} MB at {lo} "
        f"cases (+{fig[f'expand_{lo}_growth_MB']:.0f} MB over the process with the spec "
        f"read), {fig[f'expand_{hi}_peak_MB']:.0f} MB at {hi} "
        f"(+{fig[f'expand_{hi}_growth_MB']:.0f} MB; {int(fig[f'expand_{hi}_built'])} built): "
        f"{grow:+.0f} MB from {lo} to {hi} (target within {t['mem_MB']:g} MB); expansion "
        f"{fig[f'expand_{lo}_ms_per_case']:.2f} ms/case"
    )
    fig["load_after"] = os.getloadavg()[0]
    print(f"load average {fig['load_after']:.2f} at the end", flush=True)
    return fig


if __name__ == "__main__":
    main()
