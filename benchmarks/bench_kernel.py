"""Speed and accuracy of the compiled closed loop against a plain scipy loop.

The run is the nominal case (``experiments/nominal.yaml``: paper rig, NLC k_o = 750 1/s,
3 kN pulse, 1 s at 1 kHz). Printed, not asserted:

- accuracy: the largest |F - F_ref| [N] over the samples of the compiled loop (RK4, 10
  substeps) and of the scipy loop, F_ref from scipy Radau at rtol = atol scale = 1e-11
  restarted at every sample (``sim.integrator: reference``);
- speed: wall time of ``simulate(case)`` (the compiled loop, warm; best of 7) and of the
  scipy loop at the loosest tolerance whose error is at most the compiled loop's; their
  ratio; the real-time factor (simulated s per wall s);
- JIT: a fresh interpreter on an empty ``NUMBA_CACHE_DIR`` (cold compile) and a second
  fresh one on the same cache (cached load);
- per case, besides the kernel: the wall time of ``trajectory_metrics`` and of
  ``run_verdict`` on the nominal run (best of 7 rounds of 200 calls), the Python work a
  worker does per case after the compiled loop, and of ``simulate`` against the compiled
  ``closed_loop`` alone (its Python set-up: packing, the reference, the Trajectory).

The scipy loop (:func:`scipy_loop`) is the same sampled loop driven from Python: per sample
``ehbench.sim.simulate.sample_io`` (state check, sensors, controller, record), then
``solve_ivp`` over one sample period with the held current and ``ehbench.rig.model.rhs`` as
its right-hand side. It is timed two ways:

- *scipy + compiled model*: in this process, ``rhs`` and ``sample_io`` are the numba-compiled
  functions called from Python, so the ratio measures only the loop and the integrator;
- *plain scipy*: in a fresh process with ``NUMBA_DISABLE_JIT=1``, where the very same source
  of ``rhs``, the valve, sensors and controller runs as plain Python/numpy. This is the
  issue's "plain scipy implementation of the same closed loop", without a second copy of
  the model; its error is measured against the same reference.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "experiments" / "nominal.yaml"
METHODS = ("RK45", "LSODA")
RTOLS = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)  # tried loosest first, until as accurate as RK4


def nominal_case():
    from ehbench.study.spec import load_spec

    return load_spec(NOMINAL).base


def with_sim(case, **kw):
    return dataclasses.replace(case, sim=dataclasses.replace(case.sim, **kw))


def state_scale(case) -> np.ndarray:
    """Per-state magnitudes [SI] for the absolute tolerances (as the reference mode uses)."""
    from ehbench.sim.simulate import _state_scale

    return _state_scale(case)


def scipy_loop(case, method: str, rtol: float, atol_scale: float) -> np.ndarray:
    """The closed loop with solve_ivp once per control period; returns the channel data."""
    from ehbench.control import CONTROLLERS, DesignContext
    from ehbench.rig import model as m
    from ehbench.rig.sensors import initial_io, pack_sensors
    from ehbench.rig.signals import N_SIGNALS
    from ehbench.sim.simulate import N_CH, sample_io

    entry, Ts = CONTROLLERS[case.controller_kind], case.sim.Ts
    n = int(round(case.sim.duration / Ts)) + 1
    fd, dfd = case.reference.evaluate(np.arange(n) * Ts)
    ctx = DesignContext(reference=case.reference, Ts=Ts)
    cp, cs = entry.pack(case.controller, ctx), entry.initial_state(case.controller, ctx)
    p = m.pack_rig(case.rig)
    x = m.equilibrium_state(case.rig, float(fd[0]))
    sens, io = pack_sensors(case.rig.sensors, Ts), initial_io(x)
    y, prev, out = np.zeros(N_SIGNALS), np.zeros(2), np.full((n, N_CH), np.nan)
    atol = atol_scale * state_scale(case)

    def f(_t: float, s: np.ndarray, u: float) -> np.ndarray:
        dx = np.empty_like(s)
        m.rhs(s, u, p, dx)
        return dx

    for k in range(n):
        if sample_io(k, x, p, sens, io, entry.kind_id, cp, cs, y, fd, dfd, Ts, case.sim.delay,
                     prev, out) != 0:  # fmt: skip
            return out[: k + 1]
        if k + 1 < n:
            sol = solve_ivp(f, (0.0, Ts), x, method=method, rtol=rtol, atol=atol,
                            args=(float(prev[1]),))  # fmt: skip
            x[:] = sol.y[:, -1]
    return out


def force_error(data: np.ndarray, ref: np.ndarray) -> float:
    """Largest |F - F_ref| over the samples [N] (inf if the runs differ in length)."""
    from ehbench.sim.simulate import C_F

    if data.shape != ref.shape:
        return float("inf")
    return float(np.max(np.abs(data[:, C_F] - ref[:, C_F])))


def best_time(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def scipy_at_rk4_accuracy(case, ref: np.ndarray, target: float) -> dict:
    """For each method, the loosest rtol in RTOLS whose force error is <= target."""
    found = {}
    for method in METHODS:
        for rtol in RTOLS:
            start = time.perf_counter()
            data = scipy_loop(case, method, rtol, rtol)
            wall = time.perf_counter() - start
            err = force_error(data, ref)
            print(f"  scipy {method:5s} rtol=atol scale={rtol:.0e}: max|dF| = {err:.3e} N, "
                  f"{wall:.2f} s", flush=True)  # fmt: skip
            if err <= target:
                found[method] = {"rtol": rtol, "err_N": err, "wall_s": wall}
                break
    return found


JIT_SCRIPT = """
import json, sys, time
t0 = time.perf_counter()
from ehbench.study.spec import load_spec
from ehbench.sim.simulate import simulate
t1 = time.perf_counter()
case = load_spec(sys.argv[1]).base
t2 = time.perf_counter(); simulate(case); t3 = time.perf_counter(); simulate(case)
t4 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_s": t3 - t2, "warm_s": t4 - t3}))
"""


def jit_times() -> tuple[dict, dict]:
    """(cold, cached) timings of a fresh interpreter on one new NUMBA_CACHE_DIR."""
    with tempfile.TemporaryDirectory(prefix="ehbench-numba-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = []
        for _ in range(2):
            proc = subprocess.run([sys.executable, "-c", JIT_SCRIPT, str(NOMINAL)], env=env,
                                  capture_output=True, text=True, check=True)  # fmt: skip
            runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return runs[0], runs[1]


def plain_scipy(method: str, rtol: float) -> tuple[np.ndarray, float]:
    """(channel data, wall [s]) of the scipy loop in a fresh process with numba disabled."""
    with tempfile.TemporaryDirectory(prefix="ehbench-plain-") as tmp:
        out = Path(tmp) / "data.npy"
        env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
        cmd = [sys.executable, __file__, "--plain", method, repr(rtol), str(out)]
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        return np.load(out), float(proc.stdout.strip().splitlines()[-1])


def _plain_entry(method: str, rtol: str, out: str) -> None:
    """Subprocess side of :func:`plain_scipy` (run with NUMBA_DISABLE_JIT=1)."""
    case = nominal_case()
    start = time.perf_counter()
    data = scipy_loop(case, method, float(rtol), float(rtol))
    wall = time.perf_counter() - start
    np.save(out, data)
    print(wall)


def per_case_python(case) -> dict:
    """Best per-call times [ms] of the metrics, the verdict, simulate and the bare loop."""
    from ehbench.sim.evaluate import trajectory_metrics
    from ehbench.sim.simulate import simulate
    from ehbench.sim.verdict import run_verdict

    traj = simulate(case)

    def per_call(fn, calls: int) -> float:
        return best_time(lambda: [fn() for _ in range(calls)], 7) / calls

    return {
        "metrics_ms": 1e3 * per_call(lambda: trajectory_metrics(traj), 200),
        "verdict_ms": 1e3 * per_call(lambda: run_verdict(traj, case), 200),
        "simulate_ms": 1e3 * per_call(lambda: simulate(case), 5),
    }


def main() -> dict:
    from ehbench.sim.simulate import simulate

    case = nominal_case()
    duration, step = case.sim.duration, abs(case.reference.F1 - case.reference.F0)
    print(f"nominal run: {duration:g} s at Ts = {case.sim.Ts * 1e3:g} ms, RK4 with "
          f"{case.sim.substeps} substeps, step {step:g} N", flush=True)  # fmt: skip
    start = time.perf_counter()
    ref = simulate(with_sim(case, integrator="reference", rtol=1e-11, atol_scale=1e-11)).data
    print(f"  reference: scipy Radau rtol=atol scale=1e-11 per sample, "
          f"{time.perf_counter() - start:.2f} s", flush=True)  # fmt: skip
    simulate(case)  # compile or load from the cache
    rk4 = simulate(case).data
    rk4_err = force_error(rk4, ref)
    rk4_wall = best_time(lambda: simulate(case), 7)
    print(f"  compiled RK4: max|dF| = {rk4_err:.3e} N ({100 * rk4_err / step:.2e} % of step), "
          f"{rk4_wall * 1e3:.2f} ms per run", flush=True)  # fmt: skip
    per_case = per_case_python(case)
    print(f"  per case: metrics {per_case['metrics_ms']:.3f} ms, verdict "
          f"{per_case['verdict_ms']:.3f} ms, simulate {per_case['simulate_ms']:.3f} ms "
          f"({per_case['simulate_ms'] / duration:.3f} ms per simulated s)", flush=True)  # fmt: skip
    scipy = scipy_at_rk4_accuracy(case, ref, rk4_err)
    plain = {}
    for method, s in scipy.items():
        data, wall = plain_scipy(method, s["rtol"])
        plain[method] = {"rtol": s["rtol"], "err_N": force_error(data, ref), "wall_s": wall}
        print(f"  plain scipy {method} (NUMBA_DISABLE_JIT=1) rtol={s['rtol']:.0e}: max|dF| = "
              f"{plain[method]['err_N']:.3e} N, {wall:.2f} s", flush=True)  # fmt: skip
    cold, cached = jit_times()
    figures = {"rk4_err_N": rk4_err, "rk4_wall_s": rk4_wall, "rt_factor": duration / rk4_wall,
               "scipy": scipy, "plain": plain, "jit_cold": cold, "jit_cached": cached,
               **per_case}  # fmt: skip
    print_summary(figures)
    return figures


def print_summary(fig: dict) -> None:
    print("summary")
    print(f"  compiled loop: {fig['rk4_wall_s'] * 1e3:.2f} ms per 1 s run, real-time factor "
          f"{fig['rt_factor']:.0f} (simulated s per wall s)")  # fmt: skip
    for kind, label in (("scipy", "scipy + compiled model"), ("plain", "plain scipy")):
        for method, s in fig[kind].items():
            print(f"  {label}, {method} at rtol {s['rtol']:.0e} (error {s['err_N']:.2e} N, RK4 "
                  f"{fig['rk4_err_N']:.2e} N): {s['wall_s']:.2f} s; the compiled loop is "
                  f"{s['wall_s'] / fig['rk4_wall_s']:.0f}x faster")  # fmt: skip
    print("  (target: >= 100x against the plain scipy loop)")
    if "metrics_ms" in fig:
        share = 100 * (fig["metrics_ms"] + fig["verdict_ms"]) / (1e3 * fig["rk4_wall_s"])
        print(f"  per case after the loop: metrics {fig['metrics_ms']:.3f} ms, verdict "
              f"{fig['verdict_ms']:.3f} ms ({share:.0f} % of the run's simulate)")  # fmt: skip
    if not fig["scipy"]:
        print(f"  no scipy tolerance in {RTOLS} reached the RK4 error")
    for label, t in (("cold JIT (empty cache)", fig["jit_cold"]),
                     ("cached load", fig["jit_cached"])):  # fmt: skip
        print(f"  {label}: first simulate() {t['first_s']:.2f} s, warm {t['warm_s'] * 1e3:.1f} "
              f"ms, so compile/load ~{t['first_s'] - t['warm_s']:.2f} s; import "
              f"{t['import_s']:.2f} s")  # fmt: skip


if __name__ == "__main__":
    if sys.argv[1:2] == ["--plain"]:
        _plain_entry(*sys.argv[2:5])
    else:
        main()
