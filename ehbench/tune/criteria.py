"""What "well tuned" means (:class:`Criteria`) and the settings of both searches, all
recorded with a tuning result (package docstring)."""

from __future__ import annotations

from dataclasses import dataclass

from ehbench.core.fields import check_bounds, fld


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
