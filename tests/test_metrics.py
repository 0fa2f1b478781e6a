"""Tests of ehbench.sim.metrics against analytic step responses."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ehbench.reference import Pulse, StepEvent, rise_time_of_reference
from ehbench.sim.metrics import (
    ALL_METRIC_KEYS,
    METRIC_KEYS,
    band_exits,
    chatter_rate_hz,
    iae_Ns,
    max_travel_mm,
    oscillation_count,
    rms_error_N,
    run_metrics,
    steady_state_error_N,
    step_metrics,
)

DT = 1e-4  # sample period [s]
T0 = 0.1  # step time, on the grid [s]
T_END = 0.6  # end of run [s]
TAU = 0.01  # first-order time constant [s]


def _grid(t_end=T_END, dt=DT):
    return np.arange(round(t_end / dt) + 1) * dt


def _first_order(t, F0, dF, tau=TAU, t0=T0):
    """F0 + dF (1 - exp(-(t - t0)/tau)) after t0, F0 before [N]."""
    return F0 + dF * -np.expm1(-np.clip(t - t0, 0.0, None) / tau)


def _second_order(t, F0, dF, zeta, wn, t0=T0):
    """Underdamped unit step response of wn^2/(s^2 + 2 zeta wn s + wn^2), scaled [N]."""
    tau = np.clip(t - t0, 0.0, None)
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta * wn / wd * np.sin(wd * tau))
    return F0 + dF * y


def _metrics(t, F, event, F_ref=None, i=None, x=None, **kw):
    zeros = np.zeros_like(t)
    F_ref = F if F_ref is None else F_ref
    return step_metrics(
        t, F, F_ref, zeros if i is None else i, zeros if x is None else x, event, float(t[-1]), **kw
    )


# Linear interpolation of a crossing of y = 1 - exp(-t/tau) errs by at most
# dt^2 y''/(8 y') = dt^2/(8 tau) (the chord of a concave curve), at every level.
INTERP_TOL = DT**2 / (8 * TAU) + 1e-12


def test_first_order_rise_and_settling():
    t = _grid()
    F = _first_order(t, 500.0, 2000.0)
    m = _metrics(t, F, StepEvent(T0, 500.0, 2500.0, "apply", None, half_width=0.05))
    assert m["rise_time_s"] == pytest.approx(TAU * math.log(9), abs=INTERP_TOL)
    assert m["settling_time_s"] == pytest.approx(TAU * math.log(50), abs=INTERP_TOL)
    assert m["overshoot_pct"] == 0.0
    assert m["oscillation_count"] == 0.0
    assert abs(m["steady_state_error_N"]) < 1e-9


def test_second_order_overshoot_and_oscillations():
    zeta, wn = 0.3, 2 * math.pi * 10
    wd = wn * math.sqrt(1 - zeta**2)
    dt = (math.pi / wd) / 200  # the first peak, at pi/wd after t0, falls on a sample
    t = np.arange(8000) * dt
    t0 = 300 * dt
    F = _second_order(t, 1000.0, 2000.0, zeta, wn, t0=t0)
    m = _metrics(t, F, StepEvent(t0, 1000.0, 3000.0, "apply", None, half_width=100 * dt))
    ratio = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))  # successive peak ratio
    assert m["overshoot_pct"] == pytest.approx(100 * ratio, rel=1e-9)
    # peaks alternate in sign with magnitudes ratio^k; those above the 0.5 % dead band count
    n_peaks = sum(1 for k in range(1, 50) if ratio**k > 0.005)
    assert m["oscillation_count"] == n_peaks - 1 == 4


def test_downward_step_mirrors_upward():
    t = _grid()
    up = _second_order(t, 200.0, 2800.0, 0.5, 2 * math.pi * 15)
    ref = _first_order(t, 200.0, 2800.0, tau=0.005)
    i = 0.04 * np.sin(2 * math.pi * 37 * t)
    x = 1e-3 * (up - 200.0) / 2800.0
    ev_up = StepEvent(T0, 200.0, 3000.0, "apply", 0.5, half_width=0.05)
    ev_down = StepEvent(T0, 3000.0, 200.0, "remove", 0.5, half_width=0.05)
    c = 3200.0  # mirror F -> c - F maps 200 -> 3000 and 3000 -> 200
    m_up = _metrics(t, up, ev_up, ref, i, x)
    m_down = _metrics(t, c - up, ev_down, c - ref, -i, -x)
    for key in METRIC_KEYS:
        sign = -1.0 if key == "steady_state_error_N" else 1.0
        assert m_down[key] == pytest.approx(sign * m_up[key], rel=1e-9, abs=1e-9), key
    assert m_up["overshoot_pct"] > 1.0 and m_up["oscillation_count"] >= 1


def test_nonzero_initial_level_gives_same_numbers():
    t = _grid()
    y = _second_order(t, 0.0, 1.0, 0.4, 2 * math.pi * 12)
    m0 = _metrics(t, 2000.0 * y, StepEvent(T0, 0.0, 2000.0, "apply", None, 0.05))
    m1 = _metrics(t, 700.0 + 2000.0 * y, StepEvent(T0, 700.0, 2700.0, "apply", None, 0.05))
    for key in ("overshoot_pct", "rise_time_s", "settling_time_s", "oscillation_count"):
        assert m1[key] == pytest.approx(m0[key], rel=1e-9), key
    # python-control's step_info measures from zero toward the final value: on the offset
    # response that gives a different rise and a smaller overshoot percentage.
    info0, info1 = _step_info_like(t, 2000.0 * y), _step_info_like(t, 700.0 + 2000.0 * y)
    assert info0["Overshoot"] == pytest.approx(m0["overshoot_pct"], rel=1e-3)
    assert info1["Overshoot"] < 0.8 * m1["overshoot_pct"]
    assert abs(info1["RiseTime"] - m1["rise_time_s"]) > 0.2 * m1["rise_time_s"]


def _step_info_like(t, y):
    """python-control's step_info definitions on data: from zero, against y[-1]."""
    final = y[-1]
    lo = np.flatnonzero(y >= 0.1 * final)[0]
    hi = np.flatnonzero(y >= 0.9 * final)[0]
    return {"RiseTime": t[hi] - t[lo], "Overshoot": 100 * max(y.max() - final, 0) / final}


def test_constant_offset_is_the_steady_state_error():
    t = _grid()
    ref = _first_order(t, 0.0, 3000.0)
    F = ref + 12.5
    ev = StepEvent(T0, 0.0, 3000.0, "apply", 0.5, half_width=0.05)
    m = _metrics(t, F, ev, ref)
    # window [0.05, 0.45] s: default steady-state window min(0.2 x 0.4, 0.1) = 0.08 s,
    # where the first-order ref has settled to exp(-27) of the step
    assert m["steady_state_error_N"] == pytest.approx(12.5, abs=1e-6)
    assert m["iae_Ns"] == pytest.approx(12.5 * 0.4, rel=1e-9)
    assert m["rms_error_N"] == pytest.approx(12.5, rel=1e-12)
    m = _metrics(t, F, ev, ref, ss_window=0.02)
    assert m["steady_state_error_N"] == pytest.approx(12.5, abs=1e-9)
    assert steady_state_error_N(t, np.full_like(t, -3.0), 0.0, 0.1) == -3.0


def test_perfect_tracking_of_a_pulse():
    ref = Pulse(F0=100.0, F1=3100.0, t_on=0.1, t_off=0.4, T=0.02)
    t = np.arange(801) * 1e-3  # the rig's 1 kHz sampling
    F, _ = ref.evaluate(t)
    zeros = np.zeros_like(t)
    m = run_metrics(t, F, F, zeros, zeros, ref.steps())
    # 1 ms linear interpolation on the tanh: well within 0.1 ms of the analytic rise
    assert m["rise_time_s"] == pytest.approx(rise_time_of_reference(0.02), abs=1e-4)
    assert m["rise_time_s_down"] == pytest.approx(m["rise_time_s"], abs=1e-9)
    assert m["overshoot_target_pct"] == 0.0 and m["overshoot_target_pct_down"] == 0.0
    # around the settled level, the reference's own: its steady window ends where the next
    # step has moved 0.1 %, so its mean lies ~0.5 N inside the plateau (0.016 % of the step)
    assert 0.0 <= m["overshoot_pct"] < 0.02 and 0.0 <= m["overshoot_pct_down"] < 0.02
    assert m["ref_rise_time_s"] == m["rise_time_s"] and m["lag_s"] == 0.0
    assert m["iae_Ns"] == 0.0 and m["rms_error_N"] == 0.0 and m["max_error_N"] == 0.0
    assert abs(m["steady_state_error_N"]) < 1e-3 * 3000.0


def test_current_travel_and_chatter():
    t = _grid()
    i = 0.05 * np.sign(np.sin(2 * math.pi * 25 * t + 0.1))  # 25 Hz square wave, 50 mA
    x = 2e-3 * np.sin(2 * math.pi * 2 * t)
    # 2 sign changes per period; +-1 change at the window edges
    assert chatter_rate_hz(t, i) == pytest.approx(50.0, abs=1 / T_END)
    assert max_travel_mm(x + 1e-3) == pytest.approx(2.0, rel=1e-6)
    m = _metrics(t, _first_order(t, 0, 1), StepEvent(T0, 0.0, 1.0, "apply"), None, i, x)
    assert m["peak_current_mA"] == pytest.approx(50.0)
    assert m["chatter_rate_hz"] == pytest.approx(50.0, abs=1 / (T_END - T0))


def test_dead_band_ignores_noise():
    t = _grid()
    F = _first_order(t, 0.0, 1000.0) + 4.0 * np.sin(2 * math.pi * 400 * t)  # 0.4 % ripple
    assert oscillation_count(F[t > T0], 0.0, 1000.0) == 0.0


def test_iae_rms_definitions():
    t = _grid(1.0, 1e-3)
    err = np.sin(2 * math.pi * 3 * t)
    assert iae_Ns(t, err, 0 * t) == pytest.approx(2 / math.pi * 1.0, rel=1e-4)
    assert rms_error_N(err, 0 * t) == pytest.approx(1 / math.sqrt(2), rel=1e-2)


def test_never_reached_is_nan_but_it_settles():
    t = _grid()
    F = _first_order(t, 0.0, 500.0)  # only half way to the 1000 N command
    m = _metrics(t, F, StepEvent(T0, 0.0, 1000.0, "apply", None, 0.05))
    assert math.isnan(m["rise_time_s"]) and math.isnan(m["lag_90_s"])
    # it settles at 500 N: inside 20 N (2 % of the step) of it once 500 exp(-t/tau) = 20
    assert m["settling_time_s"] == pytest.approx(TAU * math.log(25), abs=INTERP_TOL)
    assert m["steady_state_error_N"] == pytest.approx(-500.0, abs=1e-6)


def test_never_settled_is_nan():
    t = _grid()
    F = _first_order(t, 0.0, 1000.0) + 100.0 * np.sin(2 * math.pi * 20 * t + 1.0)  # 10 %
    m = _metrics(t, F, StepEvent(T0, 0.0, 1000.0, "apply", None, 0.05))
    assert math.isnan(m["settling_time_s"]) and m["oscillates"] == 1.0


def test_truncated_and_diverged_runs_do_not_raise():
    t = _grid()
    F = _first_order(t, 0.0, 1000.0)
    ev = StepEvent(T0, 0.0, 1000.0, "apply", 0.5, 0.05)
    zeros = np.zeros_like(t)
    n = round(0.2 / DT)  # data stop at 0.2 s, before the window end at 0.45 s
    m = step_metrics(t, F[:n], F[:n], zeros, zeros, ev, T_END)
    assert m["rise_time_s"] == pytest.approx(TAU * math.log(9), abs=INTERP_TOL)
    assert all(math.isnan(m[k]) for k in METRIC_KEYS if k != "rise_time_s")
    F_nan = F.copy()
    F_nan[n:] = np.nan
    m2 = step_metrics(t, F_nan, F, zeros, zeros, ev, T_END)
    assert m2.keys() == m.keys()
    assert m2["rise_time_s"] == m["rise_time_s"]
    m3 = step_metrics(t[:10], F[:10], F[:10], zeros[:10], zeros[:10], ev, T_END)
    assert all(math.isnan(v) for v in m3.values())


def test_run_metrics_keys_and_absent_events():
    t = _grid()
    F = _first_order(t, 0.0, 1000.0)
    zeros = np.zeros_like(t)
    m = run_metrics(t, F, F, zeros, zeros, [StepEvent(T0, 0.0, 1000.0, "apply")])
    assert tuple(m) == ALL_METRIC_KEYS
    assert ALL_METRIC_KEYS == METRIC_KEYS + tuple(k + "_down" for k in METRIC_KEYS)
    assert not math.isnan(m["rise_time_s"])
    assert all(math.isnan(m[k + "_down"]) for k in METRIC_KEYS)
    empty = run_metrics(t, F, F, zeros, zeros, ())
    assert tuple(empty) == ALL_METRIC_KEYS and all(math.isnan(v) for v in empty.values())
    late = run_metrics(t, F, F, zeros, zeros, [StepEvent(5.0, 0.0, 1.0, "remove")])
    assert all(math.isnan(v) for v in late.values())
    assert all(math.isnan(v) for v in run_metrics([], [], [], [], [], ()).values())


def test_bad_ss_window_raises():
    t = _grid()
    F = _first_order(t, 0.0, 1000.0)
    with pytest.raises(ValueError, match="ss_window: 0.0 is not > 0"):
        _metrics(t, F, StepEvent(T0, 0.0, 1000.0, "apply"), ss_window=0.0)


@settings(max_examples=40, deadline=None)
@given(
    level=st.floats(-5e3, 5e3),
    step=st.floats(10.0, 5e3) | st.floats(-5e3, -10.0),
    zeta=st.floats(0.2, 1.5),
)
def test_property_level_invariance(level, step, zeta):
    """Shifting levels or flipping the step direction leaves the step metrics unchanged."""
    t = _grid(0.4, 2e-4)
    y = _second_order(t, 0.0, 1.0, min(zeta, 0.99), 2 * math.pi * 15)
    base = _metrics(t, 1000.0 * y, StepEvent(T0, 0.0, 1000.0, "apply", None, 0.05))
    m = _metrics(t, level + step * y, StepEvent(T0, level, level + step, "apply", None, 0.05))
    for key in ("overshoot_pct", "rise_time_s", "settling_time_s", "oscillation_count"):
        assert m[key] == pytest.approx(base[key], rel=1e-6, abs=1e-9), key


# --- the issue-13 metrics on responses with known answers ---------------------------------


def test_lag_of_a_delayed_copy_is_the_delay():
    ref = Pulse(F0=200.0, F1=3200.0, t_on=0.1, t_off=0.4, T=0.02)
    t = _grid(0.6)
    delay = 2.37e-3  # not a multiple of the sample period
    F_ref, _ = ref.evaluate(t)
    F, _ = ref.evaluate(t - delay)
    zeros = np.zeros_like(t)
    m = run_metrics(t, F, F_ref, zeros, zeros, ref.steps())
    # each crossing interpolated within dt^2 |F''| / (8 |F'|) <= 1e-8 x 80 / 8 s on the tanh
    for key in ("lag_s", "lag_10_s", "lag_90_s", "lag_s_down", "lag_10_s_down", "lag_90_s_down"):
        assert m[key] == pytest.approx(delay, abs=2e-7), key
    assert m["rise_time_s"] == pytest.approx(m["ref_rise_time_s"], abs=2e-7)
    assert m["ref_rise_time_s"] == pytest.approx(rise_time_of_reference(0.02), abs=2e-7)


def test_second_order_overshoot_peak_time_and_band_exits():
    zeta, wn = 0.25, 2 * math.pi * 10
    wd = wn * math.sqrt(1 - zeta**2)
    dt = (math.pi / wd) / 200  # the peaks, at k pi/wd after t0, fall on samples
    t = np.arange(12000) * dt
    t0 = 300 * dt
    F = _second_order(t, 1000.0, 2000.0, zeta, wn, t0=t0)
    m = _metrics(t, F, StepEvent(t0, 1000.0, 3000.0, "apply", None, half_width=100 * dt))
    ratio = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    # settled to below 1e-12 of the step over the steady window (3 s, ~58 half periods)
    assert m["overshoot_pct"] == pytest.approx(100 * ratio, rel=1e-6)
    assert m["overshoot_target_pct"] == pytest.approx(100 * ratio, rel=1e-9)
    assert m["peak_time_s"] == pytest.approx(math.pi / wd, abs=1e-12)
    assert m["undershoot_pct"] == 0.0
    # the envelope of |y - 1| is exp(-zeta wn tau) / sqrt(1 - zeta^2); the excursion
    # between two band crossings peaks at the k-th extremum, ratio^k. After first entering
    # (on the way up to the first peak, which leaves the band: exit 1) every extremum with
    # ratio^k > 0.02 is one exit
    exits = sum(1 for k in range(1, 50) if ratio**k > 0.02)
    assert all(abs(ratio**k - 0.02) > 1e-3 for k in range(1, 50))  # no extremum on the edge
    assert m["band_exits"] == exits == 4 and m["oscillates"] == 1.0


def test_band_exits_of_a_decaying_sine():
    t = _grid(1.0)
    sigma, f = 8.0, 15.0
    tau = np.clip(t - T0, 0.0, None)
    y = np.where(t >= T0, 1.0 + 0.1 * np.exp(-sigma * tau) * np.sin(2 * math.pi * f * tau), 0.0)
    # extrema of exp(-sigma tau) sin(w tau) at w tau = atan(w / sigma) + k pi
    w = 2 * math.pi * f
    peaks = [(math.atan(w / sigma) + k * math.pi) / w for k in range(40)]
    amp = [0.1 * math.exp(-sigma * p) * abs(math.sin(w * p)) for p in peaks]
    assert all(abs(a - 0.02) > 1e-4 for a in amp)  # far from the band edge against dt
    expected = sum(a > 0.02 for a in amp)
    assert band_exits(1000.0 * y, 0.0, 1000.0, 1000.0) == expected == 6
    m = _metrics(t, 1000.0 * y, StepEvent(T0, 0.0, 1000.0, "apply", None, 0.05))
    assert m["band_exits"] == expected and m["oscillates"] == 1.0
    assert band_exits(1000.0 * y, 0.0, 1000.0, 5000.0) == 0.0  # never enters


def test_offset_first_order_settles_around_its_level():
    t = _grid()
    d, A = 2000.0, 2200.0  # settles 10 % beyond the command: a steady offset of 200 N
    F = _first_order(t, 500.0, A)
    m = _metrics(t, F, StepEvent(T0, 500.0, 500.0 + d, "apply", None, half_width=0.05))
    assert m["settling_time_s"] == pytest.approx(TAU * math.log(A / (0.02 * d)), abs=INTERP_TOL)
    assert m["overshoot_pct"] == 0.0  # monotone: no transient overshoot
    assert m["overshoot_target_pct"] == pytest.approx(10.0, abs=1e-9)
    assert m["steady_state_error_N"] == pytest.approx(200.0, abs=1e-9)
    assert m["band_exits"] == 0.0 and m["oscillates"] == 0.0
    # the plateau, flat to rounding: the peak time is when it is reached to 1e-9 of the step
    assert m["peak_time_s"] == pytest.approx(TAU * math.log(A / (1e-9 * d)), abs=DT)


def test_max_error_and_transition_iae_of_a_delayed_ramp():
    t = _grid()
    d, ramp, delay = 3000.0, 0.04, 0.003  # corners on the grid: the trapezoid rule is exact
    F_ref = d * np.clip((t - (T0 - ramp / 2)) / ramp, 0.0, 1.0)
    F = d * np.clip((t - (T0 - ramp / 2) - delay) / ramp, 0.0, 1.0)
    ev = StepEvent(T0, 0.0, d, "apply", None, half_width=0.03)  # transition to T0 + 0.09 s
    m = _metrics(t, F, ev, F_ref)
    assert m["max_error_N"] == pytest.approx(d * delay / ramp, rel=1e-9)
    assert m["iae_transition_Ns"] == pytest.approx(d * delay, rel=1e-9)  # the area between
    assert m["iae_Ns"] == pytest.approx(m["iae_transition_Ns"], rel=1e-12)  # no error later
    assert m["lag_s"] == pytest.approx(delay, abs=1e-12)
    # the transition window stops at the steady window: an error there is not in it
    late = F + np.where(t > T_END - 0.05, 50.0, 0.0)
    m2 = _metrics(t, late, ev, F_ref)
    assert m2["max_error_N"] == m["max_error_N"]


def test_undershoot_of_a_dip_before_the_rise():
    t = _grid()
    dip = np.where((t >= T0) & (t < T0 + 0.01), -60.0 * np.sin(math.pi * (t - T0) / 0.01), 0.0)
    F = 100.0 + dip + _first_order(t, 0.0, 2000.0, t0=T0 + 0.01)
    m = _metrics(t, F, StepEvent(T0, 100.0, 2100.0, "apply", None, 0.05))
    assert m["undershoot_pct"] == pytest.approx(100 * 60.0 / 2000.0, rel=1e-9)  # on a sample
    down = _metrics(t, 2200.0 - F, StepEvent(T0, 2100.0, 100.0, "remove", None, 0.05))
    assert down["undershoot_pct"] == pytest.approx(m["undershoot_pct"], rel=1e-12)


def test_chatter_hysteresis_ignores_jitter_around_zero():
    t = _grid()
    square = 0.05 * np.sign(np.sin(2 * math.pi * 25 * t + 0.1))
    half = t < 0.3
    # after 0.3 s: a 300 Hz jitter of 0.5 mA (1 % of the peak, inside h = 2 %) around zero
    jitter = np.where(half, square, 5e-4 * np.sin(2 * math.pi * 300 * t))
    rate = chatter_rate_hz(t, jitter)
    assert rate == pytest.approx(chatter_rate_hz(t[half], square[half]) * 0.3 / T_END, abs=2.0)
    # the same jitter at 5 mA (10 %) is chatter: 600 changes per second in the second part
    loud = np.where(half, square, 5e-3 * np.sin(2 * math.pi * 300 * t))
    assert chatter_rate_hz(t, loud) - rate == pytest.approx(600 * 0.3 / T_END, abs=4.0)
    assert chatter_rate_hz(t, np.zeros_like(t)) == 0.0
