"""Reproducible "well-tuned" PID and LSFI: minimum ITAE (PID) or the fastest poles (LSFI)
under zero steady-state error, no sustained oscillation, a gain margin of 2 and a delay
margin of one sample, all measured by simulating the closed loop on the case's rig.

The paper compares its NLC with a "well-tuned PID" and an LSFI controller whose gains gave
"no steady state error or oscillations" on the real rig. On a noise-free simulated rig those
two conditions alone let an optimiser raise the PID gains until the loop sits just short of
its stability limit, which no experimenter would run. ehbench adds the robustness margins a
practitioner requires (``docs/controllers.md``, "Tuning", says why these):

**Criteria** (:class:`Criteria`, the same for both controllers). A run *passes* if it is
stable (status ok) and, for every step event (application and removal),
``oscillation_count <= max_oscillations`` (sign changes of F - F_to after the first peak,
0.5 % dead band, :func:`ehbench.sim.metrics.oscillation_count`; 3 or more is the "oscillation"
of CLAIMS C7). A controller meets the criteria if

- its nominal run passes and ``|steady-state error| <= ss_tol |F_to - F_from|`` for every
  event (the metrics' steady-state window);
- **gain margin** >= ``gain_margin`` (2, i.e. 6 dB) at the plant input, the valve current:
  the run with every feedback gain multiplied by ``gain_margin`` (PID: Kp, Ki, Kd; LSFI: K,
  through ``gain_scale``) passes;
- **delay margin** >= ``delay_margin`` samples (1): the run at the nominal gains with that
  much extra computation delay (``sim.delay``) passes.

Both checks run on the rig itself (spool lag, sampling, LVDT filter, supply lines). Gain
margins of 2 to 5 and phase margins of 30 to 60 degrees are the usual requirements
(Astrom and Hagglund, *Advanced PID Control*, ISA 2006); a sensitivity bound Ms <= 2, the
loosest of their MIGO design, implies gm >= 2 and pm >= 29 degrees. The delay
margin is the phase margin in the rig's own terms: one sample of computation delay is in
the range of this hardware (RIG-NOTES). A candidate failing the gain-margin check is graded
by the largest factor in [1, gain_margin] that passes (log bisection,
``margin_bisections`` steps): violation ``log(gain_margin/margin)/log(gain_margin)``.

**PID** (:func:`tune_pid`): objective ITAE, the sum over the step events of the integral of
(t - t_w)|F - F_d| over each event's metrics window [N s^2]. The search is over the PID's
shape (Ti = Kp/Ki, Td = Kd/Kp); each shape is taken at the *largest gain that meets both
margins* (:func:`shape_at_margin`: a downward scan from ``gain_top`` then log bisection), so
every candidate is as robust as required and no more. A deterministic grid of shapes, then
Nelder-Mead (bounded to the grid box) from the best grid point; a relative violation v of
the nominal criteria multiplies the objective by (1 + penalty v). No random numbers: the
same case gives the same gains.

**LSFI** (:func:`tune_lsfi`): a one-parameter family of pole sets, the dominant
(force/integral) pair at natural frequency omega with damping ``zeta_c`` and the hydraulic
pair left at its open-loop eigenvalues on the model (the sum-pressure mode is kept by the
design itself); omega is the fastest that meets the criteria: a log grid from ``omega_lo``
up to ``omega_hi_frac`` x the hydraulic frequency, then log bisection between the fastest
feasible grid point and the next one.

The result records the gains, every criterion with its measured value, the measured gain
margin (bracketed), and the search settings (:func:`result_yaml`);
``ehbench tune SPEC --controller pid|lsfi`` is the command.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml
from scipy.optimize import minimize

from ehbench.control import DesignContext
from ehbench.control.linearise import operating_force, operating_point
from ehbench.control.lsfi import LSFIParams, design_model, hydraulic_pair
from ehbench.control.model import PlantModel, pack_model
from ehbench.control.nlc import g_F
from ehbench.control.pid import PIDParams
from ehbench.core.fields import check_bounds, fld
from ehbench.core.strict import SpecError
from ehbench.sim.case import Case
from ehbench.sim.metrics import step_metrics, window_bounds
from ehbench.sim.simulate import Trajectory, simulate

KIND_OF = {PIDParams: "pid", LSFIParams: "lsfi"}


@dataclass(frozen=True)
class Criteria:
    """What "well tuned" means: the constraints every tuned controller meets."""

    ss_tol: float = fld(0.002, "", "steady-state error bound, fraction of the step", lo=0.0,
                        lo_open=True)  # fmt: skip
    max_oscillations: int = fld(2, "", "largest oscillation_count allowed per step", lo=0)
    gain_margin: float = fld(2.0, "", "factor on every feedback gain under which the loop "
                             "must still pass", lo=1.0, lo_open=True)  # fmt: skip
    delay_margin: float = fld(1.0, "", "extra computation delay [samples] under which the loop "
                            "must still pass (0: not checked)", lo=0, hi=1)  # fmt: skip
    margin_bisections: int = fld(5, "", "log bisection steps grading a failed gain margin",
                                 lo=1)  # fmt: skip

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class TuneSettings:
    """Criteria, shape grid, gain search and Nelder-Mead settings of the PID tuning (all
    recorded with the result). Shapes are (log10 Ti, log10 Td) with Ti = Kp/Ki and
    Td = Kd/Kp [s]; gains are multiples of Kp0 = k_ref/g_F."""

    criteria: Criteria = Criteria()
    k_ref: float = fld(750.0, "1/s", "loop gain that sets the gain unit Kp0 = k_ref/g_F",
                       lo=0.0, lo_open=True)  # fmt: skip
    log_ti_grid: tuple[float, float, float] = fld(
        (-3.5, -1.5, 0.5), "log10(s)", "grid of log10 Ti: first, last, step"
    )
    log_td_grid: tuple[float, float, float] = fld(
        (-4.0, -2.0, 0.5), "log10(s)", "grid of log10 Td: first, last, step"
    )
    gain_top: float = fld(2.0, "", "largest gain tried [x Kp0]", lo=0.0, lo_open=True)
    gain_ratio: float = fld(2.0**0.5, "", "ratio of the downward gain scan", lo=1.0,
                            lo_open=True)  # fmt: skip
    gain_steps: int = fld(20, "", "most steps of the downward gain scan", lo=1)
    gain_bisections: int = fld(6, "", "log bisection steps of the gain at the margins", lo=0)
    xatol: float = fld(0.01, "", "Nelder-Mead tolerance on the shape [decades]", lo=0.0,
                       lo_open=True)  # fmt: skip
    fatol: float = fld(5e-3, "", "Nelder-Mead tolerance on the objective, relative to the "
                       "best grid point's (about the effect of the gain resolution)", lo=0.0,
                       lo_open=True)  # fmt: skip
    maxfev: int = fld(80, "", "most shapes Nelder-Mead evaluates", lo=1)
    penalty: float = fld(100.0, "", "objective factor per unit of relative violation", lo=0.0)
    infeasible_cost: float = fld(1e3, "", "cost of a shape with no gain meeting the margins "
                                 "or an unstable run, x the best grid objective",
                                 lo=1.0)  # fmt: skip

    def __post_init__(self) -> None:
        check_bounds(self)
        for name in ("log_ti_grid", "log_td_grid"):
            lo, hi, step = getattr(self, name)
            if not (hi >= lo and step > 0):
                raise ValueError(f"{name}: expected (first, last, step) with last >= first "
                                 f"and step > 0, got {getattr(self, name)}")  # fmt: skip


@dataclass(frozen=True)
class LSFITuneSettings:
    """Criteria, pole family and search grid of the LSFI tuning (recorded with the result)."""

    criteria: Criteria = Criteria()
    zeta_c: float = fld(0.7, "", "damping of the dominant (force/integral) pair", lo=0.0,
                        lo_open=True)  # fmt: skip
    omega_lo: float = fld(20.0, "rad/s", "slowest dominant pair of the grid", lo=0.0,
                          lo_open=True)  # fmt: skip
    grid_ratio: float = fld(2.0**0.25, "", "ratio between grid points", lo=1.0, lo_open=True)
    omega_hi_frac: float = fld(1.0, "", "fastest grid point, x the hydraulic frequency",
                               lo=0.0, lo_open=True)  # fmt: skip
    bisections: int = fld(6, "", "log bisection steps after the grid", lo=0)

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.zeta_c == 1.0:
            raise ValueError("zeta_c: 1 gives a double pole; use e.g. 0.99 or 1.01")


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


@dataclass(frozen=True)
class Shape:
    """One PID shape at the largest gain meeting the margins: log10 Ti, log10 Td
    [log10 s], ``gain`` [x Kp0] (0: no gain found; ``capped``: ``gain_top`` passed), and
    the evaluation of that PID."""

    log_ti: float
    log_td: float
    gain: float
    capped: bool
    evaluation: Evaluation


@dataclass(frozen=True)
class TuneResult:
    """Tuned PID gains and how they were found: ``grid`` every grid shape, ``grid_best``
    the start of Nelder-Mead, ``ray`` (gain factor, ITAE) of the result's gains scaled
    down (ITAE rising as the gain falls: the margins are what limits the gain)."""

    params: PIDParams
    evaluation: Evaluation
    shape: Shape
    grid_best: Shape
    settings: TuneSettings
    grid: tuple[Shape, ...]
    n_shapes: int
    n_simulations: int
    converged: bool
    message: str
    checks: Checks
    ray: tuple[tuple[float, float], ...]

    @property
    def feasible(self) -> bool:
        return self.evaluation.feasible(self.settings.criteria)


@dataclass(frozen=True)
class LSFITuneResult:
    """Tuned LSFI poles and how they were found; ``scan`` holds (omega, Evaluation) of every
    candidate in the order tried; ``capped``: the fastest grid point was feasible."""

    params: LSFIParams
    evaluation: Evaluation
    settings: LSFITuneSettings
    hydraulic: tuple[float, float]
    scan: tuple[tuple[float, Evaluation], ...]
    capped: bool
    n_simulations: int
    checks: Checks

    @property
    def feasible(self) -> bool:
        return self.evaluation.feasible(self.settings.criteria)


# --- measuring a candidate ----------------------------------------------------------------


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
                          at_bound.status, *_delay_fields(late))  # fmt: skip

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


def _delay_fields(late: Trajectory | None) -> tuple[float, str]:
    if late is None:
        return math.nan, "not run"
    return step_measures(late)[1], late.status


def evaluate(case: Case, params: PIDParams | LSFIParams, c: Criteria = Criteria()) -> Evaluation:
    """Simulate ``params`` on ``case`` and measure the objective and every criterion."""
    check_case(case, c)
    return Bench(case).evaluate(params, c)


# --- PID ------------------------------------------------------------------------------------


def gain_unit(model: PlantModel, reference: Any, k_ref: float) -> float:
    """Kp0 = k_ref/g_F [A/N]: the proportional gain that gives the NLC's loop gain k_ref at
    the operating point of the reference (g_F of Eq 17 on the model)."""
    op = operating_point(model, operating_force(reference))
    cp = np.array(pack_model(model), dtype=np.float64)
    return k_ref / g_F(cp, op.x_p, op.p_b, op.p_t, 1.0)


def pid_of(base: PIDParams, kp: float, log_ti: float, log_td: float) -> PIDParams:
    """The PID with proportional gain kp [A/N], Ti = 10^log_ti and Td = 10^log_td [s]."""
    return dataclasses.replace(base, Kp=kp, Ki=kp / 10.0**log_ti, Kd=kp * 10.0**log_td)


def grid_points(spec: tuple[float, float, float]) -> list[float]:
    """first, first + step, ... up to last (inclusive)."""
    lo, hi, step = spec
    return [lo + k * step for k in range(int(math.floor((hi - lo) / step + 1e-9)) + 1)]


def base_pid(case: Case) -> PIDParams:
    """The PID to tune: the case's own if it is one, else defaults with the case's model."""
    if isinstance(case.controller, PIDParams):
        return case.controller
    return PIDParams(model=getattr(case.controller, "model", PlantModel()))


def shape_at_margin(bench: Bench, base: PIDParams, kp0: float, log_ti: float, log_td: float,
                    s: TuneSettings) -> Shape:  # fmt: skip
    """The largest gain of a shape that meets both margins, and that PID's evaluation.

    A gain g [x Kp0] meets them if the run at ``gain_margin`` g passes and the run at g with
    ``delay_margin`` extra samples passes. Scan down from ``gain_top`` by ``gain_ratio`` to
    the first gain that meets them, then log bisection between it and the failing gain above;
    the largest gain found to meet them is kept (the upper edge of the highest band).
    """
    c = s.criteria

    def margin_runs(g: float) -> tuple[Trajectory, Trajectory | None] | None:
        """The two margin runs at gain g, or None if one fails (the delay run is skipped
        when the gain-margin run fails)."""
        at_bound = bench.run(pid_of(base, c.gain_margin * g * kp0, log_ti, log_td))
        if not passes(at_bound, c):
            return None
        late = bench.delay_run(pid_of(base, g * kp0, log_ti, log_td), c)
        return None if late is not None and not passes(late, c) else (at_bound, late)

    g_hi, g, runs = math.inf, s.gain_top, None
    for _ in range(s.gain_steps + 1):
        runs = margin_runs(g)
        if runs is not None:
            break
        g_hi, g = g, g / s.gain_ratio
    if runs is None:
        ev = Evaluation(math.inf, math.inf, math.inf, "no gain meets the margins", 1.0,
                        math.inf, "failed", math.inf, "failed")  # fmt: skip
        return Shape(log_ti, log_td, 0.0, False, ev)
    for _ in range(s.gain_bisections if math.isfinite(g_hi) else 0):
        mid = math.sqrt(g * g_hi)
        r_mid = margin_runs(mid)
        if r_mid is not None:
            g, runs = mid, r_mid
        else:
            g_hi = mid
    nominal = bench.run(pid_of(base, g * kp0, log_ti, log_td))
    at_bound, late = runs
    ss, osc, _ = step_measures(nominal)
    ev = Evaluation(itae(nominal) if nominal.ok else math.inf, ss, osc, nominal.status,
                    c.gain_margin, step_measures(at_bound)[1], at_bound.status,
                    *_delay_fields(late))  # fmt: skip
    return Shape(log_ti, log_td, g, not math.isfinite(g_hi), ev)


def _cost(ev: Evaluation, s: TuneSettings, scale: float) -> float:
    if ev.status != "ok" or not math.isfinite(ev.itae):
        return s.infeasible_cost * scale
    return ev.itae * (1.0 + s.penalty * ev.violation(s.criteria))


def tune_pid(case: Case, settings: TuneSettings = TuneSettings()) -> TuneResult:
    """Minimum-ITAE PID shape at the largest gain meeting the margins (module docstring)."""
    s, c = settings, settings.criteria
    check_case(case, c)
    bench = Bench(case)
    base = base_pid(case)
    kp0 = gain_unit(base.model, case.reference, s.k_ref)
    seen: dict[tuple[float, float], Shape] = {}

    def shape(theta: np.ndarray) -> Shape:
        key = (float(theta[0]), float(theta[1]))
        if key not in seen:
            seen[key] = shape_at_margin(bench, base, kp0, key[0], key[1], s)
        return seen[key]

    grid = tuple(shape(np.array([ti, td])) for ti in grid_points(s.log_ti_grid)
                 for td in grid_points(s.log_td_grid))  # fmt: skip
    feasible_itae = [g.evaluation.itae for g in grid if g.evaluation.feasible(c)]
    scale = min(feasible_itae) if feasible_itae else 1.0

    def cost(theta: np.ndarray) -> float:
        return _cost(shape(theta).evaluation, s, scale) / scale

    best = min(grid, key=lambda g: (cost(np.array([g.log_ti, g.log_td])), g.log_ti, g.log_td))
    theta0 = np.array([best.log_ti, best.log_td])
    simplex = np.vstack([theta0, theta0 + np.diag([s.log_ti_grid[2], s.log_td_grid[2]])])
    opts = {"initial_simplex": simplex, "xatol": s.xatol, "fatol": s.fatol,
            "maxfev": s.maxfev}  # fmt: skip
    res = minimize(cost, theta0, method="Nelder-Mead", options=opts,
                   bounds=[s.log_ti_grid[:2], s.log_td_grid[:2]])  # fmt: skip
    final = shape(res.x)  # Nelder-Mead's best vertex: never worse than its start vertex
    params = pid_of(base, final.gain * kp0, final.log_ti, final.log_td)
    n_shapes = len(seen)
    chk = bench.checks(params, c)
    ray = tuple((f, itae(bench.run(scaled(params, f)))) for f in (0.5, 0.71, 0.84))
    return TuneResult(params, final.evaluation, final, best, s, grid, n_shapes, bench.n,
                      bool(res.success), str(res.message), chk, ray)  # fmt: skip


# --- LSFI -----------------------------------------------------------------------------------


def base_lsfi(case: Case) -> LSFIParams:
    """The LSFI to tune: the case's own if it is one, else defaults with the case's model."""
    if isinstance(case.controller, LSFIParams):
        return case.controller
    return LSFIParams(model=getattr(case.controller, "model", PlantModel()))


def lsfi_family(base: LSFIParams, omega: float, hydraulic: tuple[float, float],
                zeta_c: float) -> LSFIParams:  # fmt: skip
    """The member ``omega`` [rad/s] of the pole family: dominant pair (omega, zeta_c), the
    hydraulic pair at ``hydraulic`` = (wn [rad/s], zeta), pole placement, unscaled gains."""
    return dataclasses.replace(base, design="poles", wn=(omega, hydraulic[0]),
                               zeta=(zeta_c, hydraulic[1]), gain_scale=1.0)  # fmt: skip


def lsfi_grid(s: LSFITuneSettings, omega_h: float) -> list[float]:
    """The dominant-pair frequencies [rad/s] of the scan: omega_lo ratio^k up to
    omega_hi_frac omega_h."""
    top = s.omega_hi_frac * omega_h
    if top < s.omega_lo:
        raise SpecError(f"omega_lo: {s.omega_lo!r} is above the fastest grid point {top:.4g}")
    n = int(math.floor(math.log(top / s.omega_lo) / math.log(s.grid_ratio) + 1e-9)) + 1
    return [s.omega_lo * s.grid_ratio**k for k in range(n)]


def tune_lsfi(case: Case, settings: LSFITuneSettings = LSFITuneSettings()) -> LSFITuneResult:
    """The fastest dominant pair of the LSFI pole family that meets the criteria."""
    c = settings.criteria
    check_case(case, c)
    bench = Bench(case)
    base = base_lsfi(case)
    ctx = DesignContext(reference=case.reference, Ts=case.sim.Ts)
    hyd = hydraulic_pair(design_model(base.model, ctx))
    scan: list[tuple[float, Evaluation]] = []

    def feasible(omega: float) -> bool:
        ev = bench.evaluate(lsfi_family(base, omega, hyd, settings.zeta_c), c)
        scan.append((omega, ev))
        return ev.feasible(c)

    grid = lsfi_grid(settings, hyd[0])
    ok = [feasible(w) for w in grid]
    capped = False
    if any(ok):
        k = max(j for j, f in enumerate(ok) if f)
        lo, capped = grid[k], k == len(grid) - 1
        if not capped:
            hi = grid[k + 1]
            for _ in range(settings.bisections):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
        omega = lo
    else:  # nothing meets the criteria: the least violating, reported as infeasible
        omega = min(scan, key=lambda we: (we[1].violation(c), -we[0]))[0]
    ev = next(e for w, e in scan if w == omega)
    best = lsfi_family(base, omega, hyd, settings.zeta_c)
    return LSFITuneResult(best, ev, settings, hyd, tuple(scan), capped, bench.n,
                          bench.checks(best, c))  # fmt: skip


#: Tuning routines by controller kind (``ehbench tune --controller KIND``).
TUNERS: dict[str, Callable[[Case], TuneResult | LSFITuneResult]] = {
    "pid": tune_pid,
    "lsfi": tune_lsfi,
}


# --- records --------------------------------------------------------------------------------


def _plain(obj: Any) -> Any:
    """Tuples as lists, recursively (for YAML)."""
    if isinstance(obj, (tuple, list)):
        return [_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    return obj


def _num(v: float) -> float | str:
    """YAML-safe number: inf and nan as strings."""
    return float(v) if math.isfinite(v) else str(v)


def _criteria_dict(ev: Evaluation, c: Criteria) -> dict[str, Any]:
    return {
        "steady_state_error_frac": _num(ev.ss_error_frac),
        "steady_state_error_bound": c.ss_tol,
        "oscillation_count": _num(ev.oscillations),
        "oscillation_count_bound": c.max_oscillations,
        "status": ev.status,
        "gain_margin_required": c.gain_margin,
        "gain_margin_met": _num(ev.margin),
        "at_gain_margin": {
            "status": ev.margin_status,
            "oscillation_count": _num(ev.margin_oscillations),
        },  # fmt: skip
        "delay_margin_required_samples": c.delay_margin,
        "with_extra_delay": {
            "status": ev.delay_status,
            "oscillation_count": _num(ev.delay_oscillations),
        },  # fmt: skip
        "feasible": ev.feasible(c),
    }


def _pid_dict(r: TuneResult) -> dict[str, Any]:
    p, ev, s = r.params, r.evaluation, r.settings
    sh, gb = r.shape, r.grid_best
    return {
        "controller": {"kind": "pid", "Kp": p.Kp, "Ki": p.Ki, "Kd": p.Kd, "tau_d": p.tau_d},
        "tuning": {
            "method": "minimum ITAE over the PID shape (Ti = Kp/Ki, Td = Kd/Kp), each shape "
            "at the largest gain meeting gain margin 2 and delay margin 1 sample by "
            "simulation; zero steady-state error and no sustained oscillation at the "
            "nominal gains; grid, then Nelder-Mead (ehbench.tune)",
            "objective_itae_Ns2": ev.itae,
            "Ti_s": 10.0**sh.log_ti,
            "Td_s": 10.0**sh.log_td,
            "gain_x_Kp0": sh.gain,
            "gain_capped": sh.capped,
            "criteria": _criteria_dict(ev, s.criteria),
            "checks": {
                "gain_margin_between": [_num(r.checks.margin_lo), _num(r.checks.margin_hi)],
                "itae_with_gains_scaled": {f"x{f}": v for f, v in r.ray},
            },
            "grid_best": {
                "Ti_s": 10.0**gb.log_ti,
                "Td_s": 10.0**gb.log_td,
                "gain_x_Kp0": gb.gain,
                "objective_itae_Ns2": _num(gb.evaluation.itae),
            },  # fmt: skip
            "optimiser": {
                **dataclasses.asdict(s),
                "shapes": r.n_shapes,
                "simulations": r.n_simulations,
                "converged": r.converged,
                "message": r.message,
            },
        },
    }


def _lsfi_dict(r: LSFITuneResult) -> dict[str, Any]:
    p, ev, s = r.params, r.evaluation, r.settings
    c = s.criteria
    return {
        "controller": {
            "kind": "lsfi",
            "design": "poles",
            "wn": list(p.wn),
            "zeta": list(p.zeta),
        },  # fmt: skip
        "tuning": {
            "method": "fastest dominant pole pair (omega, zeta_c), hydraulic pair at its "
            "open-loop eigenvalues, meeting zero steady-state error, no sustained "
            "oscillation, gain margin 2 and delay margin 1 sample by simulation; log grid "
            "then bisection (ehbench.tune)",
            "omega_rad_s": p.wn[0],
            "capped_at_grid_top": r.capped,
            "hydraulic_pair": {"wn_rad_s": r.hydraulic[0], "zeta": r.hydraulic[1]},
            "objective_itae_Ns2": _num(ev.itae),
            "criteria": _criteria_dict(ev, c),
            "checks": {
                "gain_margin_between": [_num(r.checks.margin_lo), _num(r.checks.margin_hi)]
            },  # fmt: skip
            "scan": [
                {
                    "omega_rad_s": w,
                    "feasible": e.feasible(c),
                    "itae_Ns2": _num(e.itae),
                    "oscillation_count": _num(e.oscillations),
                    "steady_state_error_frac": _num(e.ss_error_frac),
                    "gain_margin_met": _num(e.margin),
                    "delay_passes": e.delay_passes(c),
                }
                for w, e in r.scan
            ],  # fmt: skip
            "optimiser": {**dataclasses.asdict(s), "simulations": r.n_simulations},
        },
    }


def result_dict(r: TuneResult | LSFITuneResult,
                provenance: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """Plain dict of a tuning result: the controller section and the tuning record (with
    ``provenance`` under ``tuning.provenance`` if given)."""
    d = _pid_dict(r) if isinstance(r, TuneResult) else _lsfi_dict(r)
    if provenance is not None:
        d["tuning"]["provenance"] = dict(provenance)
    return _plain(d)


def provenance(spec: Any, command: str) -> dict[str, Any]:
    """Where a tuning came from: date, command, spec name, rig preset and a digest of the
    rig's full parameter set (``spec`` an :class:`ehbench.study.spec.Spec`)."""
    rig = spec.doc.get("rig") or {}
    text = json.dumps(dataclasses.asdict(spec.base.rig), sort_keys=True, default=list)
    return {
        "date": datetime.date.today().isoformat(),
        "command": command,
        "spec": spec.name,
        "rig_preset": rig.get("preset", "(none)") if isinstance(rig, dict) else "(none)",
        "rig_digest": hashlib.sha256(text.encode()).hexdigest()[:16],
    }


def result_yaml(r: TuneResult | LSFITuneResult, header: str = "",
                provenance: dict[str, Any] | None = None) -> str:  # fmt: skip
    """The result as YAML, with an optional comment header (for example the command)."""
    text = yaml.safe_dump(result_dict(r, provenance), sort_keys=False, width=100)
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    return "\n".join([*lines, text])
