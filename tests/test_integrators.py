"""The sampled loop's numerics: compiled RK4 against the scipy reference integrator on the
nominal run, RK4's convergence order, the one-sample delay, and the LVDT filter and
velocity differentiation against scipy.signal."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal

from ehbench.rig import model as m
from ehbench.rig.presets import paper
from ehbench.rig.sensors import initial_io, measure, pack_sensors
from ehbench.rig.signals import N_SIGNALS, Y_V, Y_X
from ehbench.sim.evaluate import evaluate
from ehbench.sim.simulate import simulate

# the eight step metrics, application and removal; the two counts
# (oscillation_count, chatter_rate_hz) are integers per window, not compared here
CONTINUOUS = ("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_N",
              "peak_current_mA", "max_travel_mm", "iae_Ns", "rms_error_N")  # fmt: skip
# Tolerances from the agreement observed on the nominal run (RK4, 10 substeps, against Radau
# at rtol 1e-9), with a margin of 10 to 100; a run with substeps=1 (ten times coarser) must
# fail each of them (the negative controls below).
#   metrics: largest relative difference 3.5e-7 (peak_current_mA_down); substeps=1: 5e-4
REL_TOL = 1e-5
# metrics that sit at zero (removal overshoot 3e-13 points, removal steady-state error 8e-12 N)
# get an absolute floor in their own unit: observed |difference| 7.6e-14 points and 9.5e-12 N
ABS_FLOOR = {"overshoot_pct": 1e-12, "steady_state_error_N": 1e-9}
TRACE_TOL = 5e-3  # [N]; max |F_rk4 - F_ref| observed 1.3e-4 N; substeps=1: 0.36 N
CURRENT_TOL = 1e-5  # relative to max |i|; observed 3.1e-7; substeps=1: 1.0e-3
DELAY_TOL = 1e-4  # [N]; delay 0.4, RK4 against Radau: observed 3.1e-6 N; 0.6 against 0.4: 4.4 N


def _with_sim(case, **kw):
    return dataclasses.replace(case, sim=dataclasses.replace(case.sim, **kw))


@pytest.fixture(scope="module")
def reference_run(nominal_case):
    """The nominal run (1 s, application and removal) with scipy Radau restarted at every
    sample, rtol 1e-9 (the SimSettings default); a few seconds."""
    return evaluate(_with_sim(nominal_case, integrator="reference"))


def _metric_misses(got: dict, want: dict) -> list:
    """(key, got, want) of every continuous metric outside REL_TOL (or its ABS_FLOOR)."""
    misses = []
    for key in [k + s for s in ("", "_down") for k in CONTINUOUS]:
        tol = max(REL_TOL * abs(want[key]), ABS_FLOOR.get(key.removesuffix("_down"), 0.0))
        assert math.isfinite(got[key]) and math.isfinite(want[key]), key
        if not abs(got[key] - want[key]) <= tol:
            misses.append((key, got[key], want[key]))
    return misses


@pytest.fixture(scope="module")
def coarse_run(nominal_case):
    """The negative control: the nominal run with substeps=1 (h = Ts = 1 ms)."""
    return evaluate(_with_sim(nominal_case, substeps=1))


def test_rk4_metrics_match_the_reference_integrator(nominal_run, reference_run, coarse_run):
    (traj, got), (ref_traj, want) = nominal_run, reference_run
    assert traj.ok and ref_traj.ok and coarse_run[0].ok
    assert _metric_misses(got, want) == []
    assert len(_metric_misses(coarse_run[1], want)) >= 4  # observed: 11 of 16 miss


def _trace_deviation(traj, ref_traj) -> tuple[float, float]:
    """(max |F - F_ref| [N], max |i - i_ref| / max |i_ref| [-])."""
    assert traj.data.shape == ref_traj.data.shape
    d_i = np.max(np.abs(traj["i"] - ref_traj["i"])) / np.max(np.abs(ref_traj["i"]))
    return float(np.max(np.abs(traj["F"] - ref_traj["F"]))), float(d_i)


def test_rk4_force_trace_matches_the_reference_integrator(nominal_run, reference_run, coarse_run):
    d_f, d_i = _trace_deviation(nominal_run[0], reference_run[0])
    assert d_f <= TRACE_TOL and d_i <= CURRENT_TOL, (d_f, d_i)
    d_f, d_i = _trace_deviation(coarse_run[0], reference_run[0])
    assert d_f > TRACE_TOL and d_i > CURRENT_TOL, (d_f, d_i)  # substeps=1 is caught


def test_rk4_converges_at_fourth_order(nominal_case):
    """Halving the RK4 step divides the trajectory error by ~2^4: with the 40-substep run as
    the reference, err(5)/err(10) = 16 (1 - 8^-4)/(1 - 4^-4) = 16.06 for a 4th-order method;
    accepted in [10, 22] (a 3rd-order slip would give ~8). Through the application."""
    case = _with_sim(nominal_case, duration=0.25)
    F = {n: simulate(_with_sim(case, substeps=n))["F"] for n in (5, 10, 40)}
    ratio = np.max(np.abs(F[5] - F[40])) / np.max(np.abs(F[10] - F[40]))
    assert 10.0 < ratio < 22.0, ratio


def test_one_sample_delay_applies_the_previous_command(nominal_case):
    traj = simulate(_with_sim(nominal_case, delay=1, duration=0.2))
    np.testing.assert_array_equal(traj["i"][1:], traj["i_cmd"][:-1])
    assert traj["i"][0] == 0.0
    undelayed = simulate(_with_sim(nominal_case, duration=0.2))
    np.testing.assert_array_equal(undelayed["i"], undelayed["i_cmd"])


# --- sensors: the 30 Hz LVDT filter and the velocity by difference -------------------------


def _measure_series(xs: np.ndarray, Ts: float, sensors) -> tuple[np.ndarray, np.ndarray]:
    """Run the kernel's measure() over a position series; (x_m, v_m) per sample."""
    rig = dataclasses.replace(paper(), sensors=sensors)
    p, sens = m.pack_rig(rig), pack_sensors(rig.sensors, Ts)
    x = m.equilibrium_state(rig, 0.0)
    x[m.X_XP] = xs[0]
    io, y = initial_io(x), np.zeros(N_SIGNALS)
    xm, vm = np.empty_like(xs), np.empty_like(xs)
    for k, xk in enumerate(xs):
        x[m.X_XP] = xk
        measure(x, sens, p, io, Ts, y)
        xm[k], vm[k] = y[Y_X], y[Y_V]
    return xm, vm


def test_lvdt_filter_equals_scipy_lfilter():
    """First-order low-pass 1/(tau s + 1), tau = 1/(2 pi f_lvdt), discretised for a held
    input: pole a = exp(-Ts/tau) (scipy's zoh cont2discrete), applied without the zoh's
    one-sample delay: x_m[k] = a x_m[k-1] + (1 - a) x[k], started at rest at x[0]."""
    Ts, s = 1e-3, paper().sensors
    rng = np.random.default_rng(7)
    t = np.arange(400) * Ts
    xs = 2e-3 * np.sin(2 * np.pi * 12 * t) + 1e-4 * rng.standard_normal(t.size) + 5e-4
    xm, vm = _measure_series(xs, Ts, s)
    tau = 1.0 / (2 * np.pi * s.f_lvdt)
    _, den, _ = signal.cont2discrete(([1.0], [tau, 1.0]), Ts, method="zoh")
    a = -den[1]
    expected, _ = signal.lfilter([1 - a], [1.0, -a], xs, zi=[a * xs[0]])
    np.testing.assert_allclose(xm, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(vm[1:], np.diff(expected) / Ts, rtol=1e-9, atol=1e-12)
    assert vm[0] == 0.0
    # the 30 Hz filter attenuates the 12 Hz signal by |H| = 1/sqrt(1 + (12/30)^2)
    gain = np.std(xm[100:]) / np.std(xs[100:])
    assert gain == pytest.approx(1 / math.hypot(1, 12 / 30), rel=0.05)


def test_unfiltered_and_true_velocity_paths():
    Ts, xs = 1e-3, np.linspace(0.0, 1e-3, 50) ** 2
    s = dataclasses.replace(paper().sensors, lvdt_filter=False)
    xm, vm = _measure_series(xs, Ts, s)
    np.testing.assert_array_equal(xm, xs)
    np.testing.assert_allclose(vm[1:], np.diff(xs) / Ts, rtol=1e-12)


def test_fractional_delay_rk4_matches_the_reference_integrator(nominal_case):
    """delay = 0.4: the previous command holds for 0.4 Ts, the new one for the rest. The compiled
    split (_advance) and the scipy loop's split (_segments) are separate code; they must agree
    to DELAY_TOL, and RK4 at delay 0.6 (a wrong split) misses the reference at 0.4."""
    short = dict(duration=0.25)
    rk4 = simulate(_with_sim(nominal_case, delay=0.4, **short))
    ref = simulate(_with_sim(nominal_case, delay=0.4, integrator="reference", **short))
    assert np.max(np.abs(rk4["F"] - ref["F"])) < DELAY_TOL
    wrong = simulate(_with_sim(nominal_case, delay=0.6, **short))
    assert np.max(np.abs(wrong["F"] - ref["F"])) > DELAY_TOL  # the negative control
    np.testing.assert_array_equal(rk4["i"][1:], rk4["i_cmd"][:-1])  # in force at t_k: previous
    for d in (0.0, 1.0):
        other = simulate(_with_sim(nominal_case, delay=d, **short))
        assert np.max(np.abs(other["F"] - rk4["F"])) > 1e-3  # the split changes the result
