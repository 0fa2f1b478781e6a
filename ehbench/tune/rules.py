"""PID tuning by published rules from a measured plant model (``docs/controllers.md``,
"Tuning rules").

The force plant seen by the PID (valve current in, measured pressure force out) is, over the
time scale of a step, an integrator with delay (IPD),

    G(s) = k' exp(-theta s) / s,      k' [N/(A s)], theta [s],

the flow through the valve integrated by the oil column and the specimen in series, with the
spool lag, sampling and computation delay lumped into the effective delay theta.

**Identification** (:func:`identify_ipd`): a closed-loop step test on the tuning case with a
proportional controller only (Kp = ``kp_test`` x Kp0, Ki = Kd = 0); the commanded current
u[k] (held over each sample) and the measured force F_m are recorded and the IPD model is
fitted to the rising part of the application step (:func:`fit_ipd`):

    F_m(t) - F_m(t_a) = k' int_{t_a}^{t - theta} (u(s) - u(t_a)) ds,

by linear least squares in k' for each theta of a grid (``theta_step``), theta taken at the
smallest residual. On an exact IPD plant this returns its k' and theta (tested).

**SIMC** (Skogestad 2003, J. Process Control 13:291-309, Eq (26) with tau_1 -> infinity):
a PI controller, Kc = 1/(k' (tau_c + theta)), tau_I = 4 (tau_c + theta). tau_c is the
first multiple of theta in ``tau_c_factors`` (1: Skogestad's recommended "tight control")
whose PID meets both robustness margins of :class:`ehbench.tune.Criteria` on the rig.

**Tyreus-Luyben** (Tyreus and Luyben 1992, Ind. Eng. Chem. Res. 31:2625-2628): Kc = Ku/2.2,
tau_I = 2.2 Pu, tau_D = Pu/6.3, from the ultimate gain Ku and period Pu measured by an
ultimate-gain test on the rig (:func:`ultimate_gain`): the proportional-only loop, gain
raised until the oscillation in the hold no longer decays (log bisection), Pu from the
zero crossings of that oscillation (interpolated between samples), and the effective delay
theta = Pu/4 that gives the IPD model the rig's phase crossover.

The parallel PID of ``ehbench.control.pid`` takes Kp = Kc, Ki = Kc/tau_I, Kd = Kc tau_D.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ehbench.control.pid import PIDParams
from ehbench.core.fields import check_bounds, fld
from ehbench.sim.case import Case
from ehbench.sim.simulate import Trajectory
from ehbench.tune.criteria import Criteria
from ehbench.tune.margins import Bench, Checks, Evaluation, check_case, step_measures
from ehbench.tune.pid import base_pid, gain_unit

RULES = ("simc", "tyreus-luyben", "min-itae")


@dataclass(frozen=True)
class RuleSettings:
    """Settings of the identification tests and the rules (recorded with the result)."""

    criteria: Criteria = Criteria()
    k_ref: float = fld(750.0, "1/s", "loop gain that sets the gain unit Kp0 = k_ref/g_F",
                       lo=0.0, lo_open=True)  # fmt: skip
    kp_test: float = fld(0.1, "", "proportional gain of the step test [x Kp0]", lo=0.0,
                         lo_open=True)  # fmt: skip
    test_T: float = fld(1e-3, "s", "transition time T of the step test's reference (the "
                        "case's reference otherwise)", lo=0.0, lo_open=True)  # fmt: skip
    fit_span: float = fld(0.02, "s", "the fit ends this long after the step's centre t0",
                          lo=0.0, lo_open=True)  # fmt: skip
    theta_max: float = fld(0.02, "s", "largest delay of the fit's grid", lo=0.0, lo_open=True)
    theta_step: float = fld(1e-5, "s", "step of the fit's delay grid", lo=0.0, lo_open=True)
    tau_c_factors: tuple[float, ...] = fld((1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0), "",
                                           "SIMC tau_c / theta tried in order")  # fmt: skip
    ku_top: float = fld(8.0, "", "largest gain of the ultimate-gain test [x Kp0]", lo=0.0,
                        lo_open=True)  # fmt: skip
    ku_bisections: int = fld(12, "", "log bisection steps of the ultimate gain", lo=1)
    osc_window: float = fld(0.2, "s", "window at the end of the hold where a sustained "
                            "oscillation is measured", lo=0.0, lo_open=True)  # fmt: skip
    osc_tol: float = fld(0.002, "", "half peak-to-peak of the detrended force in that window "
                         "above which the oscillation is sustained, fraction of the step",
                         lo=0.0, lo_open=True)  # fmt: skip

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class IPDModel:
    """Identified integrator with delay: k' [N/(A s)], theta [s], the fit's relative rms
    residual [-] (rms misfit / largest response) and its window [s]."""

    k_prime: float
    theta: float
    residual: float
    t_start: float
    t_stop: float

    @property
    def ku(self) -> float:
        """Ultimate gain of the model [A/N]: pi / (2 k' theta)."""
        kt = self.k_prime * self.theta
        return math.pi / (2.0 * kt) if kt > 0 else math.inf

    @property
    def pu(self) -> float:
        """Ultimate period of the model [s]: 4 theta."""
        return 4.0 * self.theta


@dataclass(frozen=True)
class Ultimate:
    """Measured ultimate gain Ku [A/N] (bracket [ku_lo, ku_hi)) and period Pu [s]."""

    ku: float
    ku_lo: float
    ku_hi: float
    pu: float
    n_simulations: int


@dataclass(frozen=True)
class RuleResult:
    """A PID by a rule: gains, the rule's parameters, the identified model, the evaluation
    at the project's criteria (nominal, gain x margin, extra delay) and the margin bracket."""

    rule: str
    params: PIDParams
    evaluation: Evaluation
    checks: Checks
    settings: RuleSettings
    model: IPDModel
    kc: float
    tau_i: float
    tau_d_rule: float
    ultimate: Ultimate
    tau_c: float = math.nan
    tau_c_tried: tuple[tuple[float, bool], ...] = ()
    overshoot_pct: float = math.nan
    n_simulations: int = 0

    @property
    def feasible(self) -> bool:
        return self.evaluation.feasible(self.settings.criteria)


# --- the closed forms -------------------------------------------------------------------------


def simc_pi(k_prime: float, theta: float, tau_c: float) -> tuple[float, float]:
    """SIMC PI for k' e^{-theta s}/s: (Kc [A/N], tau_I [s])."""
    return 1.0 / (k_prime * (tau_c + theta)), 4.0 * (tau_c + theta)


def tyreus_luyben(ku: float, pu: float) -> tuple[float, float, float]:
    """Tyreus-Luyben PID: (Kc = Ku/2.2, tau_I = 2.2 Pu, tau_D = Pu/6.3)."""
    return ku / 2.2, 2.2 * pu, pu / 6.3


def parallel(base: PIDParams, kc: float, tau_i: float, tau_d: float) -> PIDParams:
    """The parallel PID (Kp, Ki, Kd) of Kc (1 + 1/(tau_I s) + tau_D s)."""
    return dataclasses.replace(base, Kp=kc, Ki=kc / tau_i, Kd=kc * tau_d)


# --- identification -------------------------------------------------------------------------


def _held_integral(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """int_{t[0]}^{t[k]} u ds for u held constant over each sample (piecewise linear)."""
    return np.concatenate([[0.0], np.cumsum(u[:-1] * np.diff(t))])


def fit_ipd(t: np.ndarray, u: np.ndarray, y: np.ndarray, t_start: float, t_stop: float,
            theta_max: float, theta_step: float) -> IPDModel:  # fmt: skip
    """Least-squares IPD fit of the response y to the held input u on [t_start, t_stop]:
    y(t) - y(t_a) = k' int_{t_a}^{t - theta} (u - u(t_a)) ds, linear in k' for each theta
    of the grid 0, theta_step, ... theta_max; the theta of the smallest residual."""
    ka = int(np.searchsorted(t, t_start - 1e-9 * (t[1] - t[0])))
    cum = _held_integral(t, u - u[ka])
    inside = (t >= t[ka]) & (t <= t_stop)
    tt, dy = t[inside], y[inside] - y[ka]
    best = (math.inf, math.nan, math.nan)
    for theta in np.arange(0.0, theta_max + 0.5 * theta_step, theta_step):
        x = np.where(tt - theta > t[ka], np.interp(tt - theta, t, cum) - cum[ka], 0.0)
        xx = float(x @ x)
        if xx <= 0.0:
            continue
        k = float(x @ dy) / xx
        sse = float(np.sum((dy - k * x) ** 2))
        if sse < best[0]:
            best = (sse, k, float(theta))
    sse, k, theta = best
    rms = math.sqrt(sse / dy.size) / max(float(np.max(np.abs(dy))), 1e-300)
    return IPDModel(k, theta, rms, float(t[ka]), float(tt[-1]))


def p_only(base: PIDParams, kp: float) -> PIDParams:
    return dataclasses.replace(base, Kp=kp, Ki=0.0, Kd=0.0)


def identify_ipd(bench: Bench, base: PIDParams, kp0: float,
                 s: RuleSettings) -> tuple[IPDModel, Trajectory]:  # fmt: skip
    """The closed-loop proportional step test and its IPD fit (module docstring)."""
    ref = dataclasses.replace(bench.case.reference, T=s.test_T)
    traj = Bench(dataclasses.replace(bench.case, reference=ref)).run(p_only(base, s.kp_test * kp0))
    bench.n += 1
    if not traj.ok:
        raise RuntimeError(f"identification step test: {traj.status} at Kp = {s.kp_test:g} "
                           "Kp0; lower kp_test")  # fmt: skip
    ev = traj.events[0]
    t = traj["t"]
    model = fit_ipd(t, traj["i_cmd"], traj["F_m"], ev.t0 - ev.half_width, ev.t0 + s.fit_span,
                    s.theta_max, s.theta_step)  # fmt: skip
    return model, traj


# --- ultimate gain --------------------------------------------------------------------------


def _sustained(traj: Trajectory, s: RuleSettings) -> tuple[bool, float]:
    """(the oscillation in the hold after the application is sustained, its period [s]).

    In the last ``osc_window`` of the hold, F_m less its linear trend: sustained if its
    half peak-to-peak exceeds ``osc_tol`` of the step and it crosses zero at least 4 times
    (two periods; a slow approach to the set point, bent, crosses its line twice)."""
    if not traj.ok:
        return True, math.nan
    ev = traj.events[0]
    t_end = ev.t_next - ev.half_width if ev.t_next is not None else float(traj["t"][-1])
    t, fm = traj["t"], traj["F_m"]
    w = (t >= t_end - s.osc_window) & (t <= t_end)
    tw, yw = t[w], fm[w]
    yw = yw - np.polyval(np.polyfit(tw, yw, 1), tw)
    amp = 0.5 * float(np.ptp(yw))
    k = np.nonzero(np.diff(np.signbit(yw).astype(int)) != 0)[0]
    crossings = tw[k] - yw[k] * (tw[k + 1] - tw[k]) / (yw[k + 1] - yw[k])  # interpolated
    sustained = amp > s.osc_tol * abs(ev.F_to - ev.F_from) and crossings.size >= 4
    period = 2.0 * float(np.mean(np.diff(crossings))) if crossings.size >= 3 else math.nan
    return sustained, period


def ultimate_gain(bench: Bench, base: PIDParams, kp0: float, s: RuleSettings) -> Ultimate:
    """Ultimate-gain test: the proportional-only loop, log bisection between the largest
    gain whose hold oscillation decays and the smallest that sustains one (module
    docstring); Pu from the sustained run at the upper end of the bracket."""
    n0 = bench.n
    lo, hi = s.kp_test * kp0, s.ku_top * kp0
    if _sustained(bench.run(p_only(base, lo)), s)[0]:
        raise RuntimeError("ultimate-gain test: the step-test gain already oscillates")
    if not _sustained(bench.run(p_only(base, hi)), s)[0]:
        raise RuntimeError(f"ultimate-gain test: no sustained oscillation up to "
                           f"{s.ku_top:g} Kp0; raise ku_top")  # fmt: skip
    for _ in range(s.ku_bisections):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if _sustained(bench.run(p_only(base, mid)), s)[0] else (mid, hi)
    _, pu = _sustained(bench.run(p_only(base, hi)), s)
    if not math.isfinite(pu):
        raise RuntimeError(f"ultimate-gain test: no period measured at {hi / kp0:.4g} Kp0 (run "
                           "not ok or fewer than 3 zero crossings in osc_window)")  # fmt: skip
    return Ultimate(math.sqrt(lo * hi), lo, hi, pu, bench.n - n0)


# --- the rules on the rig -------------------------------------------------------------------


def _evaluate(bench: Bench, params: PIDParams, c: Criteria) -> tuple[Evaluation, float]:
    ev = bench.evaluate(params, c)
    return ev, step_measures(bench.run(params))[2]


def effective_delay(ult: Ultimate) -> float:
    """theta_u = Pu/4 [s]: the delay that puts the IPD model's phase crossover (-90 deg -
    omega theta = -180 deg) at the rig's measured one, omega_u = 2 pi/Pu."""
    return ult.pu / 4.0


def tune_rule(case: Case, rule: str, settings: RuleSettings = RuleSettings()) -> RuleResult:
    """The PID of ``rule`` ('simc' or 'tyreus-luyben') on ``case`` (module docstring)."""
    if rule not in RULES[:2]:
        raise ValueError(f"rule {rule!r}: expected 'simc' or 'tyreus-luyben'")
    s, c = settings, settings.criteria
    check_case(case, c)
    bench = Bench(case)
    base = base_pid(case)
    kp0 = gain_unit(base.model, case.reference, s.k_ref)
    model, _ = identify_ipd(bench, base, kp0, s)
    ult = ultimate_gain(bench, base, kp0, s)
    if rule == "simc":
        theta = effective_delay(ult)
        tried: list[tuple[float, bool]] = []
        for f in s.tau_c_factors:
            kc, tau_i = simc_pi(model.k_prime, theta, f * theta)
            params = parallel(base, kc, tau_i, 0.0)
            ev, ov = _evaluate(bench, params, c)
            tried.append((f, ev.feasible(c)))
            if ev.feasible(c):
                break
        chk = bench.checks(params, c)
        return RuleResult(rule, params, ev, chk, s, model, kc, tau_i, 0.0, ult, f * theta,
                          tuple(tried), ov, bench.n)  # fmt: skip
    kc, tau_i, tau_d = tyreus_luyben(ult.ku, ult.pu)
    params = parallel(base, kc, tau_i, tau_d)
    ev, ov = _evaluate(bench, params, c)
    chk = bench.checks(params, c)
    return RuleResult(rule, params, ev, chk, s, model, kc, tau_i, tau_d, ult, math.nan, (),
                      ov, bench.n)  # fmt: skip
