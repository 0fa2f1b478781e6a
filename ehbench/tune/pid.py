"""Minimum-ITAE PID: each shape (Ti, Td) at the largest gain meeting both margins, a grid
of shapes, then Nelder-Mead (package docstring)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from ehbench.control.linearise import operating_force, operating_point
from ehbench.control.model import PlantModel, pack_model
from ehbench.control.nlc import g_F
from ehbench.control.pid import PIDParams
from ehbench.sim.case import Case
from ehbench.sim.simulate import Trajectory
from ehbench.tune.criteria import TuneSettings
from ehbench.tune.margins import (
    Bench,
    Checks,
    Evaluation,
    check_case,
    delay_fields,
    itae,
    passes,
    scaled,
    step_measures,
)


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
                    *delay_fields(late))  # fmt: skip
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
