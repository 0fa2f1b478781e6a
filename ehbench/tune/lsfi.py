"""The fastest LSFI of a one-parameter pole family that meets the criteria: a log grid of
the dominant pair's frequency, then log bisection (package docstring)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ehbench.control import DesignContext
from ehbench.control.lsfi import LSFIParams, design_model, hydraulic_pair
from ehbench.control.model import PlantModel
from ehbench.core.strict import SpecError
from ehbench.sim.case import Case
from ehbench.tune.criteria import LSFITuneSettings
from ehbench.tune.margins import Bench, Checks, Evaluation, check_case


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
