"""Measuring a candidate by simulating the closed loop on the case's rig: the objective
(ITAE), the steady-state error and oscillations, and the measured gain and delay margins
(package docstring)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ehbench.control.lsfi import LSFIParams
from ehbench.control.pid import PIDParams
from ehbench.core.strict import SpecError
from ehbench.sim.case import Case
from ehbench.sim.metrics import step_metrics, window_bounds
from ehbench.sim.simulate import Trajectory, simulate
from ehbench.tune.criteria import Criteria

KIND_OF = {PIDParams: "pid", LSFIParams: "lsfi"}


@dataclass(frozen=True)
class Evaluation:
    """One simulated candidate: objective [N s^2] and the measured criteria.

    ``margin`` is ``gain_margin`` if the gain-margin run passed, else the largest factor in
    [1, gain_margin) found to pass (1: none); ``margin_*`` describe the run at the full
    ``gain_margin``, ``delay_*`` the run with ``delay_margin`` extra samples ("not run" if
    ``delay_margin`` is 0).
    """

    itae: float
    ss_error_frac: float
    oscillations: float
    status: str
    margin: float
    margin_oscillations: float
    margin_status: str
    delay_oscillations: float
    delay_status: str

    def delay_passes(self, c: Criteria) -> bool:
        if c.delay_margin == 0:
            return True
        return self.delay_status == "ok" and self.delay_oscillations <= c.max_oscillations

    def violation(self, c: Criteria) -> float:
        """Sum of relative constraint violations [-] (0: feasible)."""
        v_ss = max(0.0, self.ss_error_frac / c.ss_tol - 1.0)
        v_osc = max(0.0, self.oscillations - c.max_oscillations)
        v_gm = max(0.0, math.log(c.gain_margin / self.margin) / math.log(c.gain_margin))
        v_delay = 0.0 if self.delay_passes(c) else 1.0
        return v_ss + v_osc + v_gm + v_delay

    def feasible(self, c: Criteria) -> bool:
        return self.status == "ok" and self.violation(c) == 0.0


@dataclass(frozen=True)
class Checks:
    """After-the-fact check of a result (reported, not a constraint): the measured gain
    margin lies in [margin_lo, margin_hi) (margin_hi inf if the loop still passed at the
    largest factor tried)."""

    margin_lo: float
    margin_hi: float


def itae(traj: Trajectory) -> float:
    """ITAE [N s^2]: sum over step events of int (t - t_w)|F - F_d| dt over each window."""
    t, err = traj["t"], np.abs(traj["F"] - traj["F_d"])
    total = 0.0
    for ev in traj.events:
        t_w, t_stop = window_bounds(ev, float(t[-1]))
        inside = (t >= t_w) & (t <= t_stop)
        total += float(np.trapezoid((t[inside] - t_w) * err[inside], t[inside]))
    return total


def scaled(params: PIDParams | LSFIParams, factor: float) -> PIDParams | LSFIParams:
    """The controller with every feedback gain multiplied by ``factor`` [-] (PID: Kp, Ki,
    Kd, not tau_d; LSFI: ``gain_scale``, which multiplies K after the design)."""
    if isinstance(params, PIDParams):
        return dataclasses.replace(params, Kp=factor * params.Kp, Ki=factor * params.Ki,
                                   Kd=factor * params.Kd)  # fmt: skip
    return dataclasses.replace(params, gain_scale=factor * params.gain_scale)


def run(case: Case, params: PIDParams | LSFIParams) -> Trajectory:
    """Simulate ``case`` with the controller ``params`` (its kind from the type)."""
    return simulate(dataclasses.replace(case, controller_kind=KIND_OF[type(params)],
                                        controller=params))  # fmt: skip


def step_measures(traj: Trajectory) -> tuple[float, float, float]:
    """(largest |steady-state error| as a fraction of the step, largest oscillation_count,
    largest overshoot [%]) over the run's step events; inf for an unstable run."""
    if not traj.ok:
        return math.inf, math.inf, math.inf
    t_end = float(traj["t"][-1])
    ss, osc, ov = 0.0, 0.0, 0.0
    for ev in traj.events:
        m = step_metrics(traj["t"], traj["F"], traj["F_d"], traj["i"], traj["x_p"], ev, t_end)
        ss = max(ss, abs(m["steady_state_error_N"]) / abs(ev.F_to - ev.F_from))
        osc = max(osc, m["oscillation_count"])
        ov = max(ov, m["overshoot_pct"])
    return ss, osc, ov


def passes(traj: Trajectory, c: Criteria) -> bool:
    """Stable and free of sustained oscillation (the condition of both margin checks)."""
    return traj.ok and step_measures(traj)[1] <= c.max_oscillations


def check_case(case: Case, c: Criteria) -> None:
    """Refuse a case whose delay leaves no room for the delay-margin check."""
    if case.sim.delay + c.delay_margin > 1:
        raise SpecError(f"sim.delay: {case.sim.delay} leaves no room for the delay-margin "
                        f"check of {c.delay_margin:g} sample(s) (at most 1 in all)")  # fmt: skip


class Bench:
    """The simulations of one tuning run on one case; ``n`` counts them."""

    def __init__(self, case: Case) -> None:
        self.case = case
        self.n = 0

    def run(self, params: PIDParams | LSFIParams, extra_delay: float = 0.0) -> Trajectory:
        """One closed-loop run of ``params``, optionally with extra computation delay."""
        self.n += 1
        case = self.case
        if extra_delay:
            sim = dataclasses.replace(case.sim, delay=case.sim.delay + extra_delay)
            case = dataclasses.replace(case, sim=sim)
        return run(case, params)

    def passes_at(self, params: PIDParams | LSFIParams, factor: float, c: Criteria) -> bool:
        """The run with the gains times ``factor`` passes."""
        return passes(self.run(scaled(params, factor)), c)

    def delay_run(self, params: PIDParams | LSFIParams, c: Criteria) -> Trajectory | None:
        """The run with ``delay_margin`` extra samples of delay (None if 0)."""
        return self.run(params, c.delay_margin) if c.delay_margin else None

    def evaluate(self, params: PIDParams | LSFIParams, c: Criteria) -> Evaluation:
        """The objective and every criterion of ``params`` (module docstring)."""
        traj = self.run(params)
        if not traj.ok:
            return Evaluation(math.inf, math.inf, math.inf, traj.status, 1.0, math.inf,
                              "not run", math.inf, "not run")  # fmt: skip
        ss, osc, _ = step_measures(traj)
        at_bound = self.run(scaled(params, c.gain_margin))
        margin = c.gain_margin
        if not passes(at_bound, c):  # grade the failure: the largest passing factor below
            lo, hi = 1.0, c.gain_margin
            for _ in range(c.margin_bisections):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if self.passes_at(params, mid, c) else (lo, mid)
            margin = lo
        late = self.delay_run(params, c)
        return Evaluation(itae(traj), ss, osc, traj.status, margin, step_measures(at_bound)[1],
                          at_bound.status, *delay_fields(late))  # fmt: skip

    def checks(self, params: PIDParams | LSFIParams, c: Criteria, f_max: float = 16.0,
               n: int = 8) -> Checks:  # fmt: skip
        """The measured gain margin, bracketed: doubling from ``gain_margin`` while the run
        passes (up to ``f_max``), then ``n`` log bisection steps."""
        lo, hi = 1.0, c.gain_margin
        while self.passes_at(params, hi, c):
            lo, hi = hi, 2.0 * hi
            if lo >= f_max:
                return Checks(lo, math.inf)
        for _ in range(n):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if self.passes_at(params, mid, c) else (lo, mid)
        return Checks(lo, hi)


def delay_fields(late: Trajectory | None) -> tuple[float, str]:
    if late is None:
        return math.nan, "not run"
    return step_measures(late)[1], late.status


def evaluate(case: Case, params: PIDParams | LSFIParams, c: Criteria = Criteria()) -> Evaluation:
    """Simulate ``params`` on ``case`` and measure the objective and every criterion."""
    check_case(case, c)
    return Bench(case).evaluate(params, c)
