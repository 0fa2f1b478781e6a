"""The run verdict (ehbench.sim.verdict) on synthetic trajectories built channel by channel,
one per verdict with the negatives that a careless definition would get wrong (a decaying
ring, a slow drift, a small oscillation, a brief current peak at the limit), and on real
runs of experiments/robustness.yaml."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ehbench.reference import Pulse
from ehbench.sim import verdict as V
from ehbench.sim.metrics import SS_FRACTION, SS_MAX, window_bounds
from ehbench.sim.trajectory import CHANNELS, N_CH, Trajectory

ROOT = Path(__file__).resolve().parents[1]
TS = 1e-3  # sample period [s]
N = 1001  # 1 s at 1 kHz
STEP = 3000.0  # [N]
I_RATED = 0.05  # [A], the paper rig's valve
REF = Pulse(F0=0.0, F1=STEP, t_on=0.1, t_off=0.6, T=0.02)
EVENTS = REF.steps()
CASE = SimpleNamespace(rig=SimpleNamespace(valve=SimpleNamespace(i_rated=I_RATED)))  # what
# run_verdict reads of a Case: the rig valve's rated current
T = np.arange(N) * TS
APPLY_START, APPLY_STOP = window_bounds(EVENTS[0], T[-1])
SS_START = APPLY_STOP - min(SS_FRACTION * (APPLY_STOP - APPLY_START), SS_MAX)
N_TRANSITION = round((SS_START - APPLY_START) / TS)  # samples of the apply transition (400)


def _clean_F() -> np.ndarray:
    """A clean response: the reference through a 5 ms first-order lag [N]."""
    F_d, _ = REF.evaluate(T)
    F = np.empty_like(F_d)
    F[0], a = F_d[0], math.exp(-TS / 5e-3)
    for k in range(1, N):
        F[k] = a * F[k - 1] + (1 - a) * F_d[k]
    return F


def _traj(F=None, i=None, status="ok", n=N) -> Trajectory:
    data = np.zeros((N, N_CH))
    data[:, CHANNELS.index("t")] = T
    data[:, CHANNELS.index("F_d")] = REF.evaluate(T)[0]
    data[:, CHANNELS.index("F")] = _clean_F() if F is None else F
    data[:, CHANNELS.index("i")] = 0.2 * I_RATED if i is None else i
    return Trajectory(data[:n], status, N, EVENTS)


def _in_hold(y: np.ndarray) -> np.ndarray:
    """y during the apply hold (0.2 s to 0.55 s), 0 elsewhere."""
    return np.where((T >= 0.2) & (T < 0.55), y, 0.0)


def _sine(p2p_frac: float, hz: float = 50.0) -> np.ndarray:
    """A sine of peak-to-peak ``p2p_frac`` x STEP [N] (50 Hz: the samples hit its peaks)."""
    return 0.5 * p2p_frac * STEP * np.sin(2 * np.pi * hz * T)


def test_a_clean_response_is_ok():
    assert V.run_verdict(_traj(), CASE) == "ok"


def test_a_sustained_oscillation_in_the_hold_is_a_limit_cycle():
    assert V.run_verdict(_traj(_clean_F() + _in_hold(_sine(0.03))), CASE) == "limit_cycle"


@pytest.mark.parametrize(("p2p", "verdict"), [(0.018, "ok"), (0.022, "limit_cycle")])
def test_the_peak_to_peak_threshold_is_two_percent_of_the_step(p2p, verdict):
    """10 % either side of the threshold: the amplitude decides, the crossings are there."""
    assert V.run_verdict(_traj(_clean_F() + _in_hold(_sine(p2p))), CASE) == verdict


def test_a_limit_cycle_on_removal_counts_too():
    removal_hold = np.where(T >= 0.75, _sine(0.03), 0.0)
    assert V.run_verdict(_traj(_clean_F() + removal_hold), CASE) == "limit_cycle"


def test_a_decaying_ring_is_ok():
    """A 50 Hz ring of 30 % of the step that decays with a 20 ms time constant: large
    overshoot, many sign changes early, nothing left in the steady window."""
    tau = np.clip(T - 0.12, 0.0, None)
    ring = np.where(T >= 0.12, 0.3 * STEP * np.exp(-tau / 0.02) * np.sin(2 * np.pi * 50 * tau), 0)
    assert V.run_verdict(_traj(_clean_F() + np.where(T < 0.55, ring, 0.0)), CASE) == "ok"
    # negative control: the same ring, undamped, is a limit cycle
    undamped = np.where((T >= 0.12) & (T < 0.55), 0.3 * STEP * np.sin(2 * np.pi * 50 * tau), 0)
    assert V.run_verdict(_traj(_clean_F() + undamped), CASE) == "limit_cycle"


def test_a_slow_drift_is_not_a_limit_cycle():
    """A drift of 5 % of the step per 0.1 s (2.5 x the peak-to-peak threshold within the
    0.1 s steady window) with noise of 0.1 % of the step: one crossing of the mean."""
    drift = _in_hold(0.05 * STEP * (T - 0.2) / 0.1)
    noise = 0.001 * STEP * np.random.default_rng(0).standard_normal(N)
    F = _clean_F() + drift + noise
    ss = (T >= SS_START) & (T <= APPLY_STOP)
    assert np.ptp(F[ss]) > V.LC_PEAK_TO_PEAK * STEP  # large enough to be one, by amplitude
    assert V.mean_crossings(F[ss], V.LC_HYSTERESIS * STEP) < V.LC_MIN_CROSSINGS
    assert V.run_verdict(_traj(F), CASE) == "ok"


def test_the_hysteresis_ignores_noise_about_the_mean():
    rng = np.random.default_rng(1)
    assert V.mean_crossings(0.2 * rng.standard_normal(500), 1.0) == 0  # 5 sigma band
    assert V.mean_crossings(np.sin(np.linspace(0, 4.5 * np.pi, 450)), 0.5) == 4  # 2.25 periods
    assert V.mean_crossings(np.sin(np.linspace(0, 3.5 * np.pi, 350)), 0.5) == 3  # 1.75


def _limited(n_samples: int, level: float = I_RATED, t_from: float = 0.1) -> np.ndarray:
    """The current at ``level`` for ``n_samples`` from ``t_from``, 20 % of i_rated else [A]."""
    i = np.full(N, 0.2 * I_RATED)
    k = round(t_from / TS)
    i[k : k + n_samples] = level
    return i


def test_the_current_at_its_limit_for_more_than_five_percent_of_a_transition_is_saturated():
    n = math.ceil(1.5 * V.SAT_FRACTION * N_TRANSITION)  # 7.5 % of the transition
    assert V.run_verdict(_traj(i=_limited(n)), CASE) == "saturated"
    assert V.run_verdict(_traj(i=-_limited(n)), CASE) == "saturated"  # either sign
    assert V.run_verdict(_traj(i=_limited(n, 0.999 * I_RATED)), CASE) == "saturated"  # 0.1 %
    assert V.run_verdict(_traj(i=_limited(n, 0.98 * I_RATED)), CASE) == "ok"  # 2 % below
    assert V.run_verdict(_traj(i=_limited(n, t_from=0.8)), CASE) == "saturated"  # removal


def test_a_brief_current_peak_at_the_limit_is_not_saturated():
    n = math.floor(0.5 * V.SAT_FRACTION * N_TRANSITION)  # 2.5 % of the transition
    assert V.run_verdict(_traj(i=_limited(n)), CASE) == "ok"


def test_the_current_at_its_limit_in_a_steady_window_only_is_not_a_saturated_transition():
    assert V.run_verdict(_traj(i=_limited(50, t_from=SS_START + 0.01)), CASE) == "ok"


def test_precedence_unstable_then_limit_cycle_then_saturated():
    F = _clean_F() + _in_hold(_sine(0.03))
    i = _limited(N_TRANSITION // 2)
    assert V.run_verdict(_traj(F, i), CASE) == "limit_cycle"
    assert V.run_verdict(_traj(F, i, "unstable: end stop", n=700), CASE) == "unstable"
    assert V.run_verdict(_traj(status="unstable: non-finite state", n=300), CASE) == "unstable"


# --- real runs of the robustness study ---------------------------------------------------


@cache
def _robustness() -> dict[str, object]:
    from ehbench.study.groups import expand
    from ehbench.study.spec import load_spec

    return {c.label: c.case for c in expand(load_spec(ROOT / "experiments" / "robustness.yaml"))}


def _real(label: str) -> tuple[str, Trajectory, object]:
    from ehbench.sim.simulate import simulate

    case = _robustness()[label]
    traj = simulate(case)
    return V.run_verdict(traj, case), traj, case


def test_the_nominal_nlc_is_ok():
    verdict, traj, _ = _real("comparison: kind=nlc")
    assert traj.ok and verdict == "ok"


@pytest.mark.parametrize("label", ["ko_alt: k_o=2000", "ko: k_o=2000"])
def test_the_limit_cycling_runs_are_not_ok(label):
    """On the issue-14 preset (LuGre seal, 9.39 MN/m pad) k_o = 2000 limit-cycles on both
    references, with a peak current of about 16 mA against 1.2-1.5 mA nominal (before it,
    with tanh friction on 5 MN/m, it hit the 50 mA limit, and beta_e_alt x 0.5 was a limit
    cycle too; it is ok now, 1.5 mA). Both complete (status ok): only the verdict tells."""
    verdict, traj, case = _real(label)
    assert traj.ok and verdict in ("limit_cycle", "saturated")
    assert np.max(np.abs(traj["i"])) >= 0.2 * case.rig.valve.i_rated
