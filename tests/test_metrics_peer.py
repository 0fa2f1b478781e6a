"""ehbench's step metrics against python-control's ``step_info`` (the peer definition).

Each event's window is shifted as docs/metrics.md ("Relation to python-control's
step_info") states: ``T = t - t0``, ``y = F - F_from``, ``yfinal = F_set - F_from`` (the
settled level), ``RiseTimeLimits = (0.1, 0.9)`` and the settling band made 2 % of the
commanded step. step_info takes sample times (no interpolation), ours interpolates, so
rise, settling and peak time agree within one sample period ``dt``; the overshoot is the
same sample maximum, in % of the settled step there and of the commanded step here.
"""

import math

import numpy as np
import pytest

from ehbench import load_spec, simulate, trajectory_metrics
from ehbench.reference import Pulse, StepEvent
from ehbench.sim.metrics import (
    SS_FRACTION,
    SS_MAX,
    run_metrics,
    settled_level_N,
    step_metrics,
    window_bounds,
)

control = pytest.importorskip("control")

#: (spec, overrides): NLC over k_o, the tuned PID and LSFI; each run gives its application
#: and its removal step
CASES = [
    ("nominal", []),
    ("nominal", ["controller.k_o=250"]),
    ("nominal", ["controller.k_o=1500"]),
    ("comparison", ["controller.kind=pid"]),
    ("comparison", ["controller.kind=lsfi"]),
]
SS = 0.1  # the steady window of the synthetic responses [s]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: " ".join([c[0], *c[1]]))
def run(request):
    spec, overrides = request.param
    traj = simulate(load_spec(f"experiments/{spec}.yaml", overrides).base)
    return traj, trajectory_metrics(traj)


def _peer(t, F, event, t_end, ss=None):
    """step_info on the shifted window of ``event``; and |yfinal| / |d|.

    ``ss`` [s] is the steady window; None: the metrics' default, computed as they do.
    """
    start, stop = window_bounds(event, t_end)
    ss = min(SS_FRACTION * (stop - start), SS_MAX) if ss is None else ss
    dt = t[1] - t[0]
    w = (t >= start - 1e-6 * dt) & (t <= stop + 1e-6 * dt)
    tw, Fw = t[w], F[w]
    F_set = settled_level_N(tw, Fw, ss)
    d, yfinal = event.F_to - event.F_from, F_set - event.F_from
    info = control.step_info(
        Fw - event.F_from,
        tw - event.t0,
        yfinal=yfinal,
        SettlingTimeThreshold=0.02 * abs(d) / abs(yfinal),
        RiseTimeLimits=(0.1, 0.9),
    )
    return info, abs(yfinal) / abs(d)


def _check(m, info, scale, dt, suffix=""):
    def g(k):
        return m[k + suffix]

    # one sample: step_info's crossings are the first samples at or past the levels
    assert abs(g("rise_time_s") - info["RiseTime"]) < dt
    # ours interpolates the band entry, step_info takes the sample after the last outside
    assert -1e-12 <= info["SettlingTime"] - g("settling_time_s") < dt
    assert g("overshoot_pct") == pytest.approx(info["Overshoot"] * scale, rel=1e-9, abs=1e-12)
    if g("overshoot_pct") > 0.1:  # a definite peak: the same sample
        assert g("peak_time_s") == pytest.approx(info["PeakTime"], abs=1e-9)
    else:  # a plateau: ours is the time it is reached, at or before step_info's tie pick
        assert g("peak_time_s") <= info["PeakTime"] + 1e-9


def test_simulated_runs_agree_with_step_info(run):
    traj, m = run
    t, F = traj["t"], traj["F"]
    dt = t[1] - t[0]
    t_end = t[0] + (traj.n_planned - 1) * dt
    events = {e.label: e for e in traj.events}
    for label, suffix in (("apply", ""), ("remove", "_down")):
        info, scale = _peer(t, F, events[label], t_end)
        _check(m, info, scale, dt, suffix)


def _second_order(t, zeta, wn, t0):
    tau = np.clip(t - t0, 0.0, None)
    wd = wn * math.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta * wn / wd * np.sin(wd * tau))


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.8])
def test_second_order_agrees_with_step_info(zeta):
    dt, t0 = 1e-4, 0.05
    t = np.arange(6001) * dt
    F = 500.0 + 2000.0 * _second_order(t, zeta, 2 * math.pi * 12, t0)
    ev = StepEvent(t0, 500.0, 2500.0, "apply", None, half_width=0.02)
    zeros = np.zeros_like(t)
    m = step_metrics(t, F, F, zeros, zeros, ev, float(t[-1]), ss_window=SS)
    info, scale = _peer(t, F, ev, float(t[-1]), SS)
    _check(m, info, scale, dt)
    # the continuous overshoot of this response, to the sample maximum's accuracy
    exact = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m["overshoot_pct"] == pytest.approx(exact, rel=1e-3)


def test_pure_offset_is_no_overshoot():
    """F = the reference + 14 N: steady-state error 14 N, no transient overshoot."""
    ref = Pulse(F0=0.0, F1=3000.0, t_on=0.1, t_off=0.6, T=0.02)
    t = np.arange(1001) * 1e-3
    F_ref, _ = ref.evaluate(t)
    zeros = np.zeros_like(t)
    m = run_metrics(t, F_ref + 14.0, F_ref, zeros, zeros, ref.steps())
    # the offset adds nothing to the overshoot: what is left is the reference's own, whose
    # steady window ends where the next step has moved 0.1 % (its mean is ~0.3 N below the
    # plateau), 0.0096 % here
    own = run_metrics(t, F_ref, F_ref, zeros, zeros, ref.steps())
    assert m["overshoot_pct"] == pytest.approx(own["overshoot_pct"], rel=1e-9)
    assert m["overshoot_pct"] < 0.01 and own["overshoot_target_pct"] == 0.0
    # the offset is all in the steady-state error (beside the reference's own -0.29 N)
    for s in ("", "_down"):
        err = m["steady_state_error_N" + s] - own["steady_state_error_N" + s]
        assert err == pytest.approx(14.0, abs=1e-9)
    assert m["overshoot_target_pct"] == pytest.approx(100 * 14.0 / 3000.0, abs=1e-6)
    assert m["band_exits"] == 0.0 and m["oscillates"] == 0.0
    assert m["max_error_N"] == pytest.approx(14.0, abs=1e-9)
    assert m["lag_s"] == pytest.approx(-14.0 / 3000.0 * 0.02 / 0.5, rel=0.05)  # ahead
    # the removal from 3014 N: an undershoot relative to F_from, but not to F_init
    assert m["undershoot_pct_down"] == 0.0
    # negative control: step_info on the offset trace gives no overshoot either, while the
    # old definition (beyond the command) reads the offset as one
    ev = next(e for e in ref.steps() if e.label == "apply")
    info, scale = _peer(t, F_ref + 14.0, ev, float(t[-1]))
    assert info["Overshoot"] * scale == pytest.approx(m["overshoot_pct"], rel=1e-9)
    assert m["overshoot_target_pct"] > 40 * m["overshoot_pct"]
