"""The paper's claims (``docs/claims.md``, C1..C13) as pure functions over stored metrics.

Each claim function takes an :class:`Evidence` (the records of one set of groups, by group
name, with what the claims need from each run's case) and returns a :class:`ClaimResult`:
``holds`` is True or False when the numbers decide it, None when they cannot (a group, a
grid value or a metric is missing, or the run is unstable); ``detail`` says which numbers
against which thresholds. The thresholds are the constants below, exactly as in
``docs/claims.md``; they are never adjusted to the data.

Conventions (``docs/report.md``):

- step metrics are those of the application of the step; ``_down`` keys are the removal;
- the steady-state error is ``|steady_state_error_N|`` in % of the run's step size;
- a settling time that is NaN in a run with status ``ok`` means the force did not settle
  in the window: it counts as +inf (slower than anything that settled);
- mismatch factors come from the stored ``{"scale": f}`` of the spec, or else from the
  run's value divided by the nominal run's value (Table A.1 constants as a fallback);
- grid values are matched to a relative tolerance of `MATCH_RTOL`.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ehbench.analysis.case import apply_event, flatten
from ehbench.store import RunRecord

# --- thresholds, exactly as in docs/claims.md ---
NOMINAL_KO = 750.0  #: k_o of the nominal NLC [1/s]
C1_MAX_OVERSHOOT = 2.0  #: NLC overshoot at most [%]
C2_MIN_EXCESS = 3.0  #: PID overshoot above NLC's by more than [points of %]
C2_MAX_SS_ERROR = 1.0  #: PID steady-state error at most [% of the step]
C4_MIN_SLOWER = 0.25  #: LSFI rise and settling longer than NLC's by at least [fraction]
C4_MAX_TRAVEL_RATIO = 1.01  #: LSFI max travel at most this times NLC's [-]
C6_KO_GRID = (250.0, 500.0, 750.0, 1000.0, 1500.0)  #: k_o values of C6 [1/s]
C6_NOISE = 0.05  #: allowance between neighbours for the monotonic trends [fraction]
C6_MIN_RISE_RATIO = 1.1  #: rise(250) at least this times rise(1500) [-]
C7_MAX_NOMINAL_OVERSHOOT = 2.0  #: overshoot at k_o = 750 at most [%]
C7_HIGH_KO = 1500.0  #: C7 looks at the lowest k_o >= this in the sweep [1/s]
C7_MIN_OVERSHOOT = 5.0  #: overshoot above [%] ...
C7_MIN_SIGN_CHANGES = 3  #: ... or at least this many error sign changes after the peak
C8_FACTOR = 0.75  #: beta_e mismatch factor of C8 [-]
C8_MIN_OVERSHOOT = 2.0  #: overshoot above [%]
C8_MIN_CURRENT_RATIO = 1.5  #: peak current at least this times nominal [-]
C9_FACTOR = 1.25  #: beta_e factor that is "virtually nominal" [-]
C9_RISE_TOL = 0.10  #: rise time within this fraction of nominal [-]
C9_OVERSHOOT_POINTS = 1.0  #: overshoot at most nominal + this [points of %]
C9_SLOW_FACTOR = 1.5  #: beta_e factor whose rise time exceeds nominal [-]
C10_LOW = 0.84  #: Cv factor that already overshoots [-]
C10_MIN_OVERSHOOT = 2.0  #: overshoot above [%]
C10_HIGH = 1.25  #: Cv factor that stays near nominal [-]
C10_RISE_TOL = 0.15  #: rise time within this fraction of nominal [-]
C10_OVERSHOOT_POINTS = 1.0  #: overshoot at most nominal + this [points of %]
C11_FACTOR = 0.84  #: the low-side factor compared between Cv and beta_e [-]
C12_HIGH_FACTOR = 2.0  #: the CL grid must include 200 % of nominal [-]
C12_MAX_NOMINAL_ERROR = 0.5  #: steady-state error at the nominal CL at most [% of the step]
C12_CURRENT_TOL = 0.10  #: peak current within this fraction of nominal across the grid [-]
C13_OVERSHOOT_TOL = 0.05  #: integration tolerance of the overshoot without a check [points]
C13_RISE_TOL = 1e-4  #: integration tolerance of the rise time without a check [s]
C13_OVERSHOOT_FLOOR = 0.01  #: floor of a measured overshoot tolerance [points]
C13_RISE_FLOOR = 1e-5  #: floor of a measured rise-time tolerance [s]
PORTS_EQUAL_RTOL = 1e-9  #: valve ports count as equal within this relative spread [-]
MATCH_RTOL = 1e-6  #: grid values match within this relative tolerance [-]

#: Table A.1 values, used as the nominal when no nominal run says otherwise (SI).
TABLE_A1 = {
    "controller.model.beta_e": 850e6,  # [Pa]
    "controller.model.Cv": 2.75e-6,  # [m^3/(s A Pa^0.5)]
    "controller.model.C_L": 5e-13,  # [m^3/(s Pa)]
}
KO_KEY = "controller.k_o"
BETA_KEY = "controller.model.beta_e"
CV_KEY = "controller.model.Cv"
CL_KEY = "controller.model.C_L"
PORT_KEYS = tuple(f"rig.valve.Cv{j}" for j in range(1, 5))
#: Group names the claims read (a second reference set adds the suffix ``_alt``).
CLAIM_GROUPS = (
    "comparison",
    "ko",
    "beta_e",
    "cv",
    "cl",
    "ports",
    "ports_equal",
    "integrator_check",
)
SET_SUFFIXES = ("", "_alt")
#: A rig variant of a claim set: ``<group><suffix>@<variant>`` (``ko@Ks_3MN``, ``ko_alt@x``).
VARIANT_SEP = "@"


def parse_set(name: str) -> tuple[str, str] | None:
    """(claim group, set suffix) of a group name, or None if it is no claim group.

    The suffix is one of `SET_SUFFIXES`, optionally followed by ``@<variant>`` (a non-empty
    variant name): ``ko`` -> ('ko', ''), ``ko_alt`` -> ('ko', '_alt'), ``cv@spool_160Hz``
    -> ('cv', '@spool_160Hz'), ``ports_equal_alt@x`` -> ('ports_equal', '_alt@x').
    """
    head, sep, variant = name.partition(VARIANT_SEP)
    if sep and not variant:
        return None
    for group in CLAIM_GROUPS:
        for suffix in SET_SUFFIXES:
            if head == group + suffix:
                return group, suffix + sep + variant
    return None


def is_variant(suffix: str) -> bool:
    """Whether a set suffix names a rig variant (``@<variant>`` or ``_alt@<variant>``)."""
    return VARIANT_SEP in suffix


@dataclass(frozen=True)
class CaseInfo:
    """What the claims need from a run's case beyond its metrics.

    Parameters
    ----------
    step_N : float
        Size |F_to - F_from| of the run's application step [N] (NaN if unknown).
    ports : tuple of float
        The rig's valve coefficients Cv1..Cv4 [m^3/(s A Pa^0.5)] (empty if unknown).
    integrator : str
        ``sim.integrator`` of the run ('rk4' or 'reference').
    values : dict
        The run's controller values by dotted key (SI), for mismatch factors.
    """

    step_N: float = math.nan
    ports: tuple[float, ...] = ()
    integrator: str = "rk4"
    values: Mapping[str, float] = field(default_factory=dict)

    @classmethod
    def from_case(cls, case: Mapping[str, Any]) -> CaseInfo:
        """From a stored case dict: the step size of its reference's "apply" event, the
        valve ports (all four or none), the integrator and the controller values."""
        apply = apply_event(case)
        valve = case.get("rig", {}).get("valve", {})
        ports = tuple(float(valve[f"Cv{j}"]) for j in range(1, 5) if f"Cv{j}" in valve)
        return cls(
            step_N=abs(apply.size) if apply is not None else math.nan,
            ports=ports if len(ports) == 4 else (),
            integrator=str(case.get("sim", {}).get("integrator", "rk4")),
            values=flatten("controller", case.get("controller", {})),
        )


@dataclass(frozen=True)
class Evidence:
    """The records of one claim set: group name (suffix removed) -> records, and case info."""

    groups: Mapping[str, Sequence[RunRecord]]
    cases: Mapping[str, CaseInfo] = field(default_factory=dict)
    suffix: str = ""


@dataclass(frozen=True)
class ClaimResult:
    """The verdict on one claim: True holds, False does not hold, None undecided."""

    id: str
    figure: str
    claim: str
    measured: str
    holds: bool | None
    numbers: dict[str, Any]
    detail: str

    @property
    def verdict(self) -> str:
        """'holds', 'does not hold' or 'undecided'."""
        return {True: "holds", False: "does not hold", None: "undecided"}[self.holds]


@dataclass(frozen=True)
class ClaimSpec:
    """A claim of docs/claims.md: id, figure, text, how it is measured, and its function."""

    id: str
    figure: str
    claim: str
    measured: str
    check: Callable[[Evidence], tuple[bool, dict[str, Any], str]]


class Missing(LookupError):
    """The data cannot decide a claim; the message says what is missing."""


# --- looking things up (raise Missing) ---


def _group(ev: Evidence, name: str) -> Sequence[RunRecord]:
    recs = ev.groups.get(name, ())
    if not recs:
        raise Missing(f"no group '{name}{ev.suffix}' in the results")
    return recs


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=MATCH_RTOL, abs_tol=1e-300)


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def metric(rec: RunRecord, key: str) -> float:
    """A metric of a run that must be measured; Missing if the run is not ok or it is NaN.

    A settling time (``settling_time_s``, ``_down``) that is NaN in an ok run is +inf
    (the force did not settle in the window).
    """
    if rec.status != "ok":
        raise Missing(f"'{rec.label}' is {rec.status}: {key} not measured")
    v = rec.metrics.get(key, math.nan)
    if _finite(v):
        return float(v)
    if key.startswith("settling_time_s") and key in rec.metrics:
        return math.inf
    raise Missing(f"'{rec.label}': {key} is missing")


def ss_error_pct(ev: Evidence, rec: RunRecord, key: str = "steady_state_error_N") -> float:
    """|steady-state error| of a run in % of its step size."""
    step = ev.cases.get(rec.run_id, CaseInfo()).step_N
    if not (_finite(step) and step > 0):
        raise Missing(f"'{rec.label}': step size unknown (no case info)")
    return 100.0 * abs(metric(rec, key)) / step


def base_value(ev: Evidence, key: str) -> float:
    """The nominal value of a controller key: the nominal run's, else Table A.1's."""
    nom = nominal_or_none(ev)
    if nom is not None:
        v = ev.cases.get(nom.run_id, CaseInfo()).values.get(key)
        if _finite(v) and v != 0:
            return float(v)
    if key in TABLE_A1:
        return TABLE_A1[key]
    raise Missing(f"no nominal value of {key}")


def factor(ev: Evidence, rec: RunRecord, key: str) -> float:
    """Mismatch factor of a run on ``key``: its stored scale, else value / nominal value."""
    given = rec.given.get(key)
    if isinstance(given, dict) and _finite(given.get("scale")):
        return float(given["scale"])
    v = rec.params.get(key)
    if not _finite(v):
        raise Missing(f"'{rec.label}': {key} not among its varied values")
    return float(v) / base_value(ev, key)


def _by(
    recs: Sequence[RunRecord], pick: Callable[[RunRecord], float | None], target: float
) -> RunRecord | None:
    for r in recs:
        v = pick(r)
        if v is not None and _finite(v) and _close(v, target):
            return r
    return None


def by_value(ev: Evidence, group: str, key: str, value: float) -> RunRecord:
    """The run of ``group`` whose ``key`` equals ``value`` (SI)."""
    r = _by(_group(ev, group), lambda r: r.params.get(key), value)
    if r is None:
        raise Missing(f"group '{group}{ev.suffix}' has no {key.split('.')[-1]} = {value:g}")
    return r


def by_factor(ev: Evidence, group: str, key: str, f: float) -> RunRecord:
    """The run of ``group`` at mismatch factor ``f`` of ``key``."""

    def pick(r: RunRecord) -> float | None:
        try:
            return factor(ev, r, key)
        except Missing:
            return None

    r = _by(_group(ev, group), pick, f)
    if r is None:
        raise Missing(f"group '{group}{ev.suffix}' has no {key.split('.')[-1]} x {f:g}")
    return r


def by_controller(ev: Evidence, kind: str) -> RunRecord:
    """The run of ``comparison`` with controller ``kind``."""
    for r in _group(ev, "comparison"):
        if r.controller == kind:
            return r
    raise Missing(f"group 'comparison{ev.suffix}' has no {kind.upper()} run")


def nominal_or_none(ev: Evidence) -> RunRecord | None:
    """The nominal NLC run: the NLC of ``comparison``, else ``ko`` at k_o = 750."""
    for r in ev.groups.get("comparison", ()):
        if r.controller == "nlc":
            return r
    return _by(ev.groups.get("ko", ()), lambda r: r.params.get(KO_KEY), NOMINAL_KO)


def nominal(ev: Evidence) -> RunRecord:
    """The nominal NLC run; Missing if neither comparison nor ko at 750 is there."""
    r = nominal_or_none(ev)
    if r is None:
        raise Missing(f"no nominal NLC run (comparison{ev.suffix} or ko{ev.suffix} at 750)")
    return r


def group_nominal(ev: Evidence, group: str, key: str) -> RunRecord:
    """The factor-1 run of a mismatch group, else the nominal run."""
    try:
        return by_factor(ev, group, key, 1.0)
    except Missing:
        return nominal(ev)


# --- formatting ---


def _ms(v: float) -> str:
    return "inf (did not settle)" if v == math.inf else f"{1e3 * v:.2f} ms"


def _pct(v: float) -> str:
    return f"{v:.2f} %"


def _ok(flag: bool) -> str:
    return "ok" if flag else "FAILS"


def _r(v: float) -> float:
    """A number for the table: 4 significant digits (inf kept)."""
    return v if not math.isfinite(v) else float(f"{v:.4g}")


# --- the claims ---


def check_c1(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    nom = nominal(ev)
    os_ = metric(nom, "overshoot_pct")
    holds = os_ <= C1_MAX_OVERSHOOT
    detail = f"NLC ('{nom.label}') overshoot {_pct(os_)} <= {C1_MAX_OVERSHOOT} %"
    return holds, {"nlc_overshoot_pct": _r(os_)}, detail


def check_c2(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    pid, nlc = by_controller(ev, "pid"), by_controller(ev, "nlc")
    os_p, os_n = metric(pid, "overshoot_pct"), metric(nlc, "overshoot_pct")
    ss = ss_error_pct(ev, pid)
    a, b = os_p > os_n + C2_MIN_EXCESS, ss <= C2_MAX_SS_ERROR
    nums = {
        "pid_overshoot_pct": _r(os_p),
        "nlc_overshoot_pct": _r(os_n),
        "pid_ss_error_pct_of_step": _r(ss),
    }
    detail = (
        f"PID overshoot {_pct(os_p)} > NLC {_pct(os_n)} + {C2_MIN_EXCESS} [{_ok(a)}]; "
        f"PID |e_ss| {ss:.3f} % of step <= {C2_MAX_SS_ERROR} % [{_ok(b)}]"
    )
    return a and b, nums, detail


def _three(ev: Evidence) -> dict[str, RunRecord]:
    return {k: by_controller(ev, k) for k in ("nlc", "pid", "lsfi")}


def _per_kind(runs: Mapping[str, RunRecord], key: str) -> dict[str, float]:
    return {k: metric(r, key) for k, r in runs.items()}


def _beats_all(
    values: Mapping[str, float], kind: str, better: Callable[[float, float], bool]
) -> bool:
    """Whether ``kind``'s value is better than every other kind's."""
    return all(better(values[kind], v) for k, v in values.items() if k != kind)


def _numbers(values: Mapping[str, float], name: str) -> dict[str, float]:
    return {f"{k}_{name}": _r(v) for k, v in values.items()}


def _listing(values: Mapping[str, float], fmt: Callable[[float], str]) -> str:
    return ", ".join(f"{k.upper()} {fmt(v)}" for k, v in values.items())


def _mm(v: float) -> str:
    return f"{v:.3f}"


def check_c3(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    runs = _three(ev)
    travel, peak = _per_kind(runs, "max_travel_mm"), _per_kind(runs, "peak_current_mA")
    a = _beats_all(travel, "pid", operator.gt)
    b = _beats_all(peak, "pid", operator.gt)
    nums = {**_numbers(travel, "max_travel_mm"), **_numbers(peak, "peak_current_mA")}
    tr, pk = _listing(travel, _mm), _listing(peak, _mm)
    detail = (
        f"max travel [mm] {tr}: PID largest [{_ok(a)}]; "
        f"peak current [mA] {pk}: PID largest [{_ok(b)}]"
    )
    return a and b, nums, detail


def check_c4(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    lsfi, nlc = by_controller(ev, "lsfi"), by_controller(ev, "nlc")
    rise = (metric(lsfi, "rise_time_s"), metric(nlc, "rise_time_s"))
    settle = (metric(lsfi, "settling_time_s"), metric(nlc, "settling_time_s"))
    travel = (metric(lsfi, "max_travel_mm"), metric(nlc, "max_travel_mm"))
    k = 1.0 + C4_MIN_SLOWER
    a, b = rise[0] >= k * rise[1], settle[0] >= k * settle[1]
    c = travel[0] <= C4_MAX_TRAVEL_RATIO * travel[1]
    nums = {
        "lsfi_rise_s": _r(rise[0]),
        "nlc_rise_s": _r(rise[1]),
        "lsfi_settling_s": _r(settle[0]),
        "nlc_settling_s": _r(settle[1]),
        "lsfi_max_travel_mm": _r(travel[0]),
        "nlc_max_travel_mm": _r(travel[1]),
    }
    detail = (
        f"rise LSFI {_ms(rise[0])} >= {k:g} x NLC {_ms(rise[1])} [{_ok(a)}]; "
        f"settling LSFI {_ms(settle[0])} >= {k:g} x NLC {_ms(settle[1])} [{_ok(b)}]; "
        f"travel LSFI {travel[0]:.3f} <= {C4_MAX_TRAVEL_RATIO} x NLC {travel[1]:.3f} mm "
        f"[{_ok(c)}]"
    )
    return a and b and c, nums, detail


def check_c5(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    runs = _three(ev)
    settle = _per_kind(runs, "settling_time_s")
    peak_n, peak_p = metric(runs["nlc"], "peak_current_mA"), metric(runs["pid"], "peak_current_mA")
    a = _beats_all(settle, "nlc", operator.lt)
    b = peak_n < peak_p
    nums = {
        **_numbers(settle, "settling_s"),
        "nlc_peak_current_mA": _r(peak_n),
        "pid_peak_current_mA": _r(peak_p),
    }
    st = _listing(settle, _ms)
    detail = (
        f"settling {st}: NLC smallest [{_ok(a)}]; peak current NLC {peak_n:.3f} < "
        f"PID {peak_p:.3f} mA [{_ok(b)}]"
    )
    return a and b, nums, detail


def check_c6(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    runs = [by_value(ev, "ko", KO_KEY, k) for k in C6_KO_GRID]
    rise = [metric(r, "rise_time_s") for r in runs]
    peak = [metric(r, "peak_current_mA") for r in runs]
    a = all(r1 <= (1 + C6_NOISE) * r0 for r0, r1 in zip(rise, rise[1:], strict=False))
    b = all(p1 >= (1 - C6_NOISE) * p0 for p0, p1 in zip(peak, peak[1:], strict=False))
    c = rise[0] >= C6_MIN_RISE_RATIO * rise[-1]
    nums = {
        **{f"rise_s@{k:g}": _r(v) for k, v in zip(C6_KO_GRID, rise, strict=True)},
        **{f"peak_current_mA@{k:g}": _r(v) for k, v in zip(C6_KO_GRID, peak, strict=True)},
    }
    grid = "/".join(f"{k:g}" for k in C6_KO_GRID)
    detail = (
        f"k_o {grid}: rise [ms] {' '.join(f'{1e3 * v:.2f}' for v in rise)} non-increasing "
        f"(+{C6_NOISE:.0%}) [{_ok(a)}]; peak current [mA] "
        f"{' '.join(f'{v:.3f}' for v in peak)} non-decreasing (-{C6_NOISE:.0%}) [{_ok(b)}]; "
        f"rise(250)/rise(1500) = {rise[0] / rise[-1]:.3f} >= {C6_MIN_RISE_RATIO} [{_ok(c)}]"
    )
    return a and b and c, nums, detail


def check_c7(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    try:
        nom = by_value(ev, "ko", KO_KEY, NOMINAL_KO)
    except Missing:
        nom = nominal(ev)
    os_nom = metric(nom, "overshoot_pct")
    lowest = C7_HIGH_KO * (1 - MATCH_RTOL)
    high = [
        r for r in _group(ev, "ko") if _finite(r.params.get(KO_KEY)) and r.params[KO_KEY] >= lowest
    ]
    if not high:
        raise Missing(f"group 'ko{ev.suffix}' has no k_o >= {C7_HIGH_KO:g}")
    hi = min(high, key=lambda r: r.params[KO_KEY])
    os_hi, osc = metric(hi, "overshoot_pct"), metric(hi, "oscillation_count")
    a = os_nom <= C7_MAX_NOMINAL_OVERSHOOT
    b = os_hi > C7_MIN_OVERSHOOT or osc >= C7_MIN_SIGN_CHANGES
    k = hi.params[KO_KEY]
    nums = {
        "overshoot_pct@750": _r(os_nom),
        f"overshoot_pct@{k:g}": _r(os_hi),
        f"oscillation_count@{k:g}": osc,
    }
    detail = (
        f"overshoot at 750: {_pct(os_nom)} <= {C7_MAX_NOMINAL_OVERSHOOT} % [{_ok(a)}]; "
        f"at {k:g}: overshoot {_pct(os_hi)} > {C7_MIN_OVERSHOOT} % or sign changes "
        f"{osc:g} >= {C7_MIN_SIGN_CHANGES} [{_ok(b)}]"
    )
    return a and b, nums, detail


def _mismatch(ev: Evidence, group: str, key: str, f: float) -> tuple[RunRecord, RunRecord]:
    return by_factor(ev, group, key, f), group_nominal(ev, group, key)


def check_c8(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    low, nom = _mismatch(ev, "beta_e", BETA_KEY, C8_FACTOR)
    os_, rise, rise_n = (
        metric(low, "overshoot_pct"),
        metric(low, "rise_time_s"),
        metric(nom, "rise_time_s"),
    )
    pk, pk_n = metric(low, "peak_current_mA"), metric(nom, "peak_current_mA")
    a, b, c = os_ > C8_MIN_OVERSHOOT, rise < rise_n, pk >= C8_MIN_CURRENT_RATIO * pk_n
    nums = {
        "overshoot_pct": _r(os_),
        "rise_s": _r(rise),
        "nominal_rise_s": _r(rise_n),
        "peak_current_mA": _r(pk),
        "nominal_peak_current_mA": _r(pk_n),
    }
    detail = (
        f"beta_e x {C8_FACTOR}: overshoot {_pct(os_)} > {C8_MIN_OVERSHOOT} % [{_ok(a)}]; "
        f"rise {_ms(rise)} < nominal {_ms(rise_n)} [{_ok(b)}]; peak current {pk:.3f} >= "
        f"{C8_MIN_CURRENT_RATIO} x {pk_n:.3f} mA (ratio {pk / pk_n:.2f}) [{_ok(c)}]"
    )
    return a and b and c, nums, detail


def _near_nominal(
    ev: Evidence, group: str, key: str, f: float, rise_tol: float, points: float
) -> tuple[bool, dict[str, Any], str]:
    run, nom = _mismatch(ev, group, key, f)
    rise, rise_n = metric(run, "rise_time_s"), metric(nom, "rise_time_s")
    os_, os_n = metric(run, "overshoot_pct"), metric(nom, "overshoot_pct")
    dev = abs(rise - rise_n) / rise_n
    a, b = dev <= rise_tol, os_ <= os_n + points
    name = key.split(".")[-1]
    nums = {
        f"{name}x{f:g}_rise_s": _r(rise),
        "nominal_rise_s": _r(rise_n),
        f"{name}x{f:g}_overshoot_pct": _r(os_),
        "nominal_overshoot_pct": _r(os_n),
    }
    detail = (
        f"{name} x {f:g}: rise {_ms(rise)} vs nominal {_ms(rise_n)} ({dev:.1%} <= "
        f"{rise_tol:.0%}) [{_ok(a)}]; overshoot {_pct(os_)} <= {_pct(os_n)} + {points:g} "
        f"[{_ok(b)}]"
    )
    return a and b, nums, detail


def check_c9(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    ab, nums, detail = _near_nominal(
        ev, "beta_e", BETA_KEY, C9_FACTOR, C9_RISE_TOL, C9_OVERSHOOT_POINTS
    )
    slow, nom = _mismatch(ev, "beta_e", BETA_KEY, C9_SLOW_FACTOR)
    rise, rise_n = metric(slow, "rise_time_s"), metric(nom, "rise_time_s")
    c = rise > rise_n
    nums[f"beta_ex{C9_SLOW_FACTOR:g}_rise_s"] = _r(rise)
    detail += f"; beta_e x {C9_SLOW_FACTOR:g}: rise {_ms(rise)} > nominal {_ms(rise_n)} [{_ok(c)}]"
    return ab and c, nums, detail


def check_c10(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    low = by_factor(ev, "cv", CV_KEY, C10_LOW)
    os_low = metric(low, "overshoot_pct")
    a = os_low > C10_MIN_OVERSHOOT
    bc, nums, detail = _near_nominal(ev, "cv", CV_KEY, C10_HIGH, C10_RISE_TOL, C10_OVERSHOOT_POINTS)
    nums = {f"Cvx{C10_LOW:g}_overshoot_pct": _r(os_low), **nums}
    detail = (
        f"Cv x {C10_LOW:g}: overshoot {_pct(os_low)} > {C10_MIN_OVERSHOOT} % [{_ok(a)}]; " + detail
    )
    return a and bc, nums, detail


def interpolated_overshoot(ev: Evidence, group: str, key: str, f: float) -> tuple[float, str]:
    """Overshoot of ``group`` at factor ``f``: the run's, or linear between its neighbours."""
    try:
        return metric(by_factor(ev, group, key, f), "overshoot_pct"), "measured"
    except Missing:
        pass
    pts = []
    for r in _group(ev, group):
        try:
            pts.append((factor(ev, r, key), r))
        except Missing:
            continue
    below = [p for p in pts if p[0] < f]
    above = [p for p in pts if p[0] > f]
    if not below or not above:
        raise Missing(f"group '{group}{ev.suffix}' does not bracket x {f:g}")
    (f0, r0), (f1, r1) = max(below, key=lambda p: p[0]), min(above, key=lambda p: p[0])
    y0, y1 = metric(r0, "overshoot_pct"), metric(r1, "overshoot_pct")
    return y0 + (y1 - y0) * (f - f0) / (f1 - f0), f"interpolated between x {f0:g} and x {f1:g}"


def check_c11(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    os_cv = metric(by_factor(ev, "cv", CV_KEY, C11_FACTOR), "overshoot_pct")
    os_be, how = interpolated_overshoot(ev, "beta_e", BETA_KEY, C11_FACTOR)
    holds = os_cv >= os_be
    nums = {
        f"Cvx{C11_FACTOR:g}_overshoot_pct": _r(os_cv),
        f"beta_ex{C11_FACTOR:g}_overshoot_pct": _r(os_be),
        "beta_e_value": how,
    }
    detail = (
        f"overshoot at Cv x {C11_FACTOR:g} {_pct(os_cv)} >= at beta_e x {C11_FACTOR:g} "
        f"{_pct(os_be)} ({how})"
    )
    return holds, nums, detail


def _strictly_monotonic(ys: Sequence[float]) -> bool:
    d = [b - a for a, b in zip(ys, ys[1:], strict=False)]
    return all(x > 0 for x in d) or all(x < 0 for x in d)


def check_c12(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    recs = _group(ev, "cl")
    cl_nom = base_value(ev, CL_KEY)
    grid = sorted(
        ((float(r.params[CL_KEY]), r) for r in recs if _finite(r.params.get(CL_KEY))),
        key=lambda p: p[0],
    )
    if not any(v < 0 for v, _ in grid):
        raise Missing(f"group 'cl{ev.suffix}' has no negative C_L")
    if not any(_close(v, C12_HIGH_FACTOR * cl_nom) for v, _ in grid):
        raise Missing(f"group 'cl{ev.suffix}' has no C_L at {C12_HIGH_FACTOR:.0%} of nominal")
    nom = next((r for v, r in grid if _close(v, cl_nom)), None)
    if nom is None:
        raise Missing(f"group 'cl{ev.suffix}' has no run at the nominal C_L")
    # signed errors for monotonicity, |error| in % of the step at the nominal
    errs = [metric(r, "steady_state_error_N") for _, r in grid]
    peaks = [metric(r, "peak_current_mA") for _, r in grid]
    e_nom, pk_nom = ss_error_pct(ev, nom), metric(nom, "peak_current_mA")
    a = _strictly_monotonic(errs)
    b = e_nom <= C12_MAX_NOMINAL_ERROR
    dev = max(abs(p - pk_nom) / pk_nom for p in peaks)
    c = dev <= C12_CURRENT_TOL
    pct = [100 * v / cl_nom for v, _ in grid]
    nums = {
        **{f"ss_error_N@{p:.0f}%": _r(e) for p, e in zip(pct, errs, strict=True)},
        "nominal_ss_error_pct_of_step": _r(e_nom),
        "max_peak_current_dev": _r(dev),
    }
    detail = (
        f"C_L {'/'.join(f'{p:.0f}' for p in pct)} % of nominal: e_ss [N] "
        f"{' '.join(f'{e:.1f}' for e in errs)} strictly monotonic [{_ok(a)}]; at nominal "
        f"{e_nom:.3f} % of step <= {C12_MAX_NOMINAL_ERROR} % [{_ok(b)}]; peak current "
        f"within {dev:.1%} of nominal <= {C12_CURRENT_TOL:.0%} [{_ok(c)}]"
    )
    return a and b and c, nums, detail


def _ports(ev: Evidence, rec: RunRecord) -> tuple[float, ...]:
    vals = tuple(rec.params.get(k) for k in PORT_KEYS)
    if all(_finite(v) for v in vals):
        return tuple(float(v) for v in vals)  # type: ignore[arg-type]
    return tuple(ev.cases.get(rec.run_id, CaseInfo()).ports)


def _equal(ports: tuple[float, ...]) -> bool:
    return max(ports) - min(ports) <= PORTS_EQUAL_RTOL * max(abs(p) for p in ports)


def ports_pair(ev: Evidence) -> tuple[RunRecord, RunRecord]:
    """(per-port run, equal-port run): from ``ports`` (a zip of both) or ``ports_equal`` with
    the nominal run as the per-port one."""
    per, eq = None, None
    for r in ev.groups.get("ports", ()):
        p = _ports(ev, r)
        if len(p) == 4:
            eq, per = (r, per) if _equal(p) else (eq, per or r)
    eq = next((r for r in ev.groups.get("ports_equal", ()) if r.controller == "nlc"), eq)
    if eq is None:
        raise Missing(f"no equal-port run (group ports_equal{ev.suffix} or ports{ev.suffix})")
    per = per or nominal(ev)
    p = _ports(ev, per)
    if len(p) == 4 and _equal(p):
        raise Missing(f"'{per.label}' has equal valve ports: no per-port run to compare")
    return per, eq


def _diff(rec: RunRecord, ref: RunRecord, key: str) -> float:
    return max(abs(metric(rec, k) - metric(ref, k)) for k in (key, key + "_down"))


def tolerance(ev: Evidence) -> tuple[float, float, str]:
    """Integration tolerance (overshoot [points], rise [s], source) for C13.

    From group ``integrator_check``: the largest |rk4 - reference| of overshoot and rise
    (application and removal) over its reference-integrator runs, each paired with its rk4
    run (the same params, else the nominal run), floored at `C13_OVERSHOOT_FLOOR` and
    `C13_RISE_FLOOR`; without that group, `C13_OVERSHOOT_TOL` and `C13_RISE_TOL`.
    """
    recs = ev.groups.get("integrator_check", ())
    refs = [r for r in recs if _integrator(ev, r) == "reference"]
    if not refs:
        return C13_OVERSHOOT_TOL, C13_RISE_TOL, "default constants (no integrator_check group)"
    d_os, d_rise = 0.0, 0.0
    try:
        for ref in refs:
            rk4 = _rk4_partner(ev, recs, ref)
            d_os = max(d_os, _diff(rk4, ref, "overshoot_pct"))
            d_rise = max(d_rise, _diff(rk4, ref, "rise_time_s"))
    except Missing as exc:
        return C13_OVERSHOOT_TOL, C13_RISE_TOL, f"default constants (integrator_check: {exc})"
    return (
        max(d_os, C13_OVERSHOOT_FLOOR),
        max(d_rise, C13_RISE_FLOOR),
        f"integrator_check{ev.suffix}: max |rk4 - reference| over {len(refs)} run(s)",
    )


def _integrator(ev: Evidence, r: RunRecord) -> str:
    v = r.params.get("sim.integrator")
    return v if isinstance(v, str) else ev.cases.get(r.run_id, CaseInfo()).integrator


def _rk4_partner(ev: Evidence, recs: Sequence[RunRecord], ref: RunRecord) -> RunRecord:
    others = {k: v for k, v in ref.params.items() if k != "sim.integrator"}
    for r in recs:
        mine = {k: v for k, v in r.params.items() if k != "sim.integrator"}
        if _integrator(ev, r) == "rk4" and mine == others:
            return r
    return nominal(ev)


def check_c13(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    per, eq = ports_pair(ev)
    tol_os, tol_rise, source = tolerance(ev)

    def asym(r: RunRecord) -> tuple[float, float]:
        return (
            abs(metric(r, "overshoot_pct") - metric(r, "overshoot_pct_down")),
            abs(metric(r, "rise_time_s") - metric(r, "rise_time_s_down")),
        )

    (o1, r1), (o0, r0) = asym(per), asym(eq)
    a = o1 > tol_os or r1 > tol_rise
    b = o0 <= tol_os and r0 <= tol_rise
    nums = {
        "per_port_overshoot_asym_pts": _r(o1),
        "per_port_rise_asym_s": _r(r1),
        "equal_port_overshoot_asym_pts": _r(o0),
        "equal_port_rise_asym_s": _r(r0),
        "tol_overshoot_pts": _r(tol_os),
        "tol_rise_s": _r(tol_rise),
        "tolerance": source,
    }
    detail = (
        f"per-port |OS-OS_down| {o1:.3f} pts, |rise-rise_down| {1e3 * r1:.3f} ms: one > tol "
        f"({tol_os:.3f} pts, {1e3 * tol_rise:.3f} ms) [{_ok(a)}]; equal ports {o0:.3f} pts, "
        f"{1e3 * r0:.3f} ms: both <= tol [{_ok(b)}]; tolerance: {source}"
    )
    return a and b, nums, detail


CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec("C1", "4", "The nominal NLC does not overshoot.", "NLC overshoot <= 2 %", check_c1),
    ClaimSpec(
        "C2",
        "4",
        "The well-tuned PID overshoots (and must, to reach zero steady-state error).",
        "PID overshoot > NLC overshoot + 3 points; PID steady-state error <= 1 % of the step",
        check_c2,
    ),
    ClaimSpec(
        "C3",
        "4",
        "PID compresses the specimen most and needs the most current.",
        "PID max piston travel and peak current are the largest of NLC, PID, LSFI",
        check_c3,
    ),
    ClaimSpec(
        "C4",
        "4",
        "LSFI is sluggish.",
        "LSFI rise time and 2 % settling time both > "
        "NLC's by >= 25 %; LSFI max travel <= 1.01 x NLC's",
        check_c4,
    ),
    ClaimSpec(
        "C5",
        "4",
        "The NLC is best overall on rise, settling, overshoot and current together.",
        "NLC settling time is the smallest of the three, and NLC peak current < PID peak current",
        check_c5,
    ),
    ClaimSpec(
        "C6",
        "5",
        "Raising k_o shortens the rise time and raises the current.",
        "over k_o in {250, 500, 750, 1000, 1500}: rise time non-increasing, peak current "
        "non-decreasing (5 % noise allowance between neighbours), and rise(250) >= 1.1 "
        "rise(1500)",
        check_c6,
    ),
    ClaimSpec(
        "C7",
        "5",
        "Above about k_o = 1500 the response overshoots and oscillates.",
        "overshoot at k_o = 750 <= 2 %; at the lowest k_o >= 1500 in the sweep, overshoot "
        "> 5 % or an oscillation of >= 3 sign changes of the error after the peak",
        check_c7,
    ),
    ClaimSpec(
        "C8",
        "6",
        "A lower beta_e in the controller is faster and overshoots at -25 %; "
        "the current peak rises steeply.",
        "beta_e x 0.75: overshoot > 2 %, rise time < nominal, peak current >= 1.5 x nominal",
        check_c8,
    ),
    ClaimSpec(
        "C9",
        "6",
        "A higher beta_e is gentler and +25 % is virtually nominal.",
        "beta_e x 1.25: rise time within 10 % of nominal and overshoot <= nominal + 1 "
        "point; beta_e x 1.5: rise time > nominal",
        check_c9,
    ),
    ClaimSpec(
        "C10",
        "7",
        "A lower Cv overshoots already at -16 %; +25 % stays near nominal.",
        "Cv x 0.84: overshoot > 2 %; Cv x 1.25: rise time within 15 % of nominal, "
        "overshoot <= nominal + 1 point",
        check_c10,
    ),
    ClaimSpec(
        "C11",
        "6, 7",
        "The response is more sensitive to Cv than to beta_e on the low side.",
        "overshoot at Cv x 0.84 >= overshoot at beta_e x 0.84 (the beta_e grid "
        "must include 0.84, or the value is interpolated and said so)",
        check_c11,
    ),
    ClaimSpec(
        "C12",
        "8",
        "A wrong CL shows as a steady-state force offset, and barely changes the current.",
        "steady-state error strictly monotonic in the controller's CL "
        "over its grid (which includes a negative value and 200 %), error at nominal CL "
        "<= 0.5 % of the step, peak current within 10 % of nominal across the grid",
        check_c12,
    ),
    ClaimSpec(
        "C13",
        "7, 8",
        "Application and removal of the step are not symmetric when the "
        "valve ports differ and the controller averages them.",
        "with the per-port Cv of "
        "Table A.1 in the rig, |overshoot - overshoot_down| or |rise - rise_down| differs "
        "by more than the integration tolerance, and the asymmetry vanishes (within "
        "tolerance) when the rig's ports are made equal",
        check_c13,
    ),
)


def evaluate_claim(spec: ClaimSpec, ev: Evidence) -> ClaimResult:
    """One claim's verdict; None (undecided) with the reason if the data cannot decide it."""
    try:
        holds, numbers, detail = spec.check(ev)
    except Missing as exc:
        return ClaimResult(
            spec.id, spec.figure, spec.claim, spec.measured, None, {}, f"undecided: {exc}"
        )
    return ClaimResult(
        spec.id, spec.figure, spec.claim, spec.measured, bool(holds), numbers, detail
    )


def evaluate_claims(ev: Evidence) -> list[ClaimResult]:
    """Every claim of `CLAIMS` on one evidence set."""
    return [evaluate_claim(spec, ev) for spec in CLAIMS]


def split_sets(
    records: Sequence[RunRecord], cases: Mapping[str, CaseInfo] | None = None
) -> dict[str, Evidence]:
    """The claim sets present, by suffix: '' (plain group names), '_alt', and any rig variant
    ``@<variant>`` / ``_alt@<variant>`` found in the group names (`parse_set`).

    A set is present if it has at least one of `CLAIM_GROUPS`; each Evidence maps the group
    names without the suffix to their records. Order: '' and '_alt' first, then the variant
    sets in the order their first group appears in ``records``.
    """
    by_set: dict[str, dict[str, list[RunRecord]]] = {s: {} for s in SET_SUFFIXES}
    for r in records:
        parsed = parse_set(r.study)
        if parsed is not None:
            group, suffix = parsed
            by_set.setdefault(suffix, {}).setdefault(group, []).append(r)
    return {
        suffix: Evidence(
            {g: tuple(groups[g]) for g in CLAIM_GROUPS if g in groups}, dict(cases or {}), suffix
        )
        for suffix, groups in by_set.items()
        if groups
    }


def counts(results: Sequence[ClaimResult]) -> dict[str, int]:
    """How many hold, do not hold, and are undecided."""
    out = {"holds": 0, "does not hold": 0, "undecided": 0}
    for r in results:
        out[r.verdict] += 1
    return out
