"""The paper's claims (``docs/claims.md``, C1..C14, version 2) as pure functions over
stored metrics.

Each claim function takes an :class:`Evidence` (the records of one set of groups, by group
name, with what the claims need from each run's case) and returns a :class:`ClaimResult`:
``holds`` is True or False when the numbers decide it, None when they cannot (a group, a
grid value or a metric is missing, or the run is unstable); ``detail`` prints, for every
sub-test, its own numbers, the test in words and its own ``[ok]`` or ``[FAILS]`` (an
"or" says which branch held). The thresholds are the constants below, exactly as in
``docs/claims.md``; they are never adjusted to the data.

Conventions (``docs/claims.md``, ``docs/metrics.md``):

- step metrics are those of the application of the step; ``_down`` keys are the removal;
- "faster / slower" is the lag at 50 % of the step (``lag_s``), "overshoot" the transient
  overshoot beyond the settled level (``overshoot_pct``), "oscillates" ``oscillates`` (the
  force leaves the 2 % band around its settled level at least 3 times);
- the reference's own 10-90 % rise, which scales the lag tolerances of C4, C9 and C10, is
  the stored ``ref_rise_time_s`` of the set's nominal run (43.9 ms at T = 0.02 s);
- the steady-state error is ``|steady_state_error_N|`` in % of the run's step size;
- a settling time that is NaN in a run with status ``ok`` means the force did not settle
  in the window: it counts as +inf (slower than anything that settled);
- mismatch factors come from the stored ``{"scale": f}`` of the spec, or else from the
  run's value divided by the nominal run's value (Table A.1 constants as a fallback);
- grid values are matched to a relative tolerance of `MATCH_RTOL`.

The onset gain (``ehbench onset``) is a result, not a claim: :func:`evaluate_claims` takes
it optionally (any object with the attributes of :class:`Onset`) and attaches it to C7 and
C8, whose table rows print it (``ehbench.report.tables``).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from ehbench.analysis.case import apply_event, flatten
from ehbench.store import NO_VERDICT, RunRecord

# --- thresholds, exactly as in docs/claims.md ---
NOMINAL_KO = 750.0  #: k_o of the nominal NLC [1/s]
C1_MAX_OVERSHOOT = 2.0  #: NLC overshoot at most [%]
C1_VERDICT = "ok"  #: the nominal NLC's run verdict must be this
C2_MIN_EXCESS = 3.0  #: PID overshoot above NLC's by more than [points of %]
C2_MAX_SS_ERROR = 1.0  #: PID steady-state error at most [% of the step]
C4_MIN_LAG_EXCESS = 0.25  #: LSFI lag above NLC's by more than [fraction of the ref's rise]
C4_MIN_SETTLING_RATIO = 1.25  #: LSFI settling time at least this times NLC's [-]
C4_MAX_TRAVEL_RATIO = 1.01  #: LSFI max travel at most this times NLC's [-]
C6_KO_GRID = (250.0, 500.0, 750.0, 1000.0, 1500.0)  #: k_o values of C6 [1/s]
C6_LAG_REL_ALLOWANCE = 0.05  #: lag may rise between neighbours by 5 % ... [fraction]
C6_LAG_ABS_ALLOWANCE = 0.05e-3  #: ... or 0.05 ms, whichever is larger [s]
C6_CURRENT_ALLOWANCE = 0.05  #: peak current may fall between neighbours by [fraction]
C6_MIN_LAG_DROP = 1e-3  #: lag(250) - lag(1500) at least (one sampling period) [s]
C7_MAX_NOMINAL_OVERSHOOT = 2.0  #: overshoot at k_o = 750 at most [%]
C7_HIGH_KO = 1500.0  #: C7 looks at the lowest k_o >= this in the sweep [1/s]
C7_MIN_OVERSHOOT = 5.0  #: overshoot above [%], or it oscillates (``oscillates`` = 1)
C8_FACTOR = 0.75  #: beta_e mismatch factor of C8 [-]
C8_MIN_OVERSHOOT = 2.0  #: overshoot above [%]
C8_MIN_CURRENT_RATIO = 1.5  #: peak current at least this times nominal [-]
C9_FACTOR = 1.25  #: beta_e factor that is "virtually nominal" [-]
C9_LAG_TOL = 0.10  #: lag within this fraction of the reference's rise of nominal [-]
C9_OVERSHOOT_POINTS = 1.0  #: overshoot at most nominal + this [points of %]
C9_SLOW_FACTOR = 1.5  #: beta_e factor whose lag exceeds nominal [-]
C10_LOW = 0.84  #: Cv factor that already overshoots [-]
C10_MIN_OVERSHOOT = 2.0  #: overshoot above [%]
C10_HIGH = 1.25  #: Cv factor that stays near nominal [-]
C10_LAG_TOL = 0.15  #: lag within this fraction of the reference's rise of nominal [-]
C10_OVERSHOOT_POINTS = 1.0  #: overshoot at most nominal + this [points of %]
C11_FACTOR = 0.84  #: the low-side factor compared between Cv and beta_e [-]
C12_HIGH_FACTOR = 2.0  #: the CL grid must include 200 % of nominal [-]
C12_MAX_NOMINAL_ERROR = 0.5  #: steady-state error at the nominal CL at most [% of the step]
C12_CURRENT_TOL = 0.10  #: peak current within this fraction of nominal across the grid [-]
C13_OVERSHOOT_TOL = 0.05  #: integration tolerance of the overshoot without a check [points]
C13_LAG_TOL = 1e-4  #: integration tolerance of the lag without a check [s]
C13_OVERSHOOT_FLOOR = 0.01  #: floor of a measured overshoot tolerance [points]
C13_LAG_FLOOR = 1e-5  #: floor of a measured lag tolerance [s]
C14_KI_FACTOR = 0.25  #: the PID's integral gain factor of C14 [-]
PORTS_EQUAL_RTOL = 1e-9  #: valve ports count as equal within this relative spread [-]
MATCH_RTOL = 1e-6  #: grid values (and "all else equal") match within this [-]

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
KI_KEY = "controller.Ki"  #: the PID's integral gain (ehbench.control.pid.PIDParams.Ki)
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
    "pid_ki",
)
SET_SUFFIXES = ("", "_alt")
#: A rig variant of a claim set: ``<group><suffix>@<variant>`` (``ko@Ks_3MN``, ``ko_alt@x``).
VARIANT_SEP = "@"


class Onset(Protocol):
    """The onset gain of a claim set, as ``ehbench onset`` stores it (read elsewhere).

    Attributes: ``k_onset`` [1/s], the smallest k_o at which the nominal NLC overshoots by
    more than 2 % or oscillates; ``k_lo``, ``k_hi`` [1/s], the bracket of the bisection;
    ``criterion`` (text); ``n_runs``, the simulations it took.
    """

    @property
    def k_onset(self) -> float: ...
    @property
    def k_lo(self) -> float: ...
    @property
    def k_hi(self) -> float: ...
    @property
    def criterion(self) -> str: ...
    @property
    def n_runs(self) -> int: ...


#: The claims whose table rows carry the onset gain.
ONSET_CLAIMS = ("C7", "C8")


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
    onset: Onset | None = None  #: the set's onset gain, on C7 and C8 only (a result)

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


def ref_rise(ev: Evidence, nom: RunRecord | None = None) -> float:
    """The reference's own 10-90 % rise [s]: ``ref_rise_time_s`` of the nominal run ``nom``
    (the set's nominal NLC if None)."""
    return metric(nom if nom is not None else nominal(ev), "ref_rise_time_s")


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


def _frac(x: float) -> str:
    """A fraction as a percentage in the table's style: 0.05 -> '5 %'."""
    return f"{100 * x:g} %"


def _run_verdict(rec: RunRecord) -> str:
    """' (run verdict: X)' for a run whose verdict is not 'ok', else ''."""
    return "" if rec.verdict == "ok" else f" (run verdict: {rec.verdict})"


def _r(v: float) -> float:
    """A number for the table: 4 significant digits (inf kept)."""
    return v if not math.isfinite(v) else float(f"{v:.4g}")


# --- the claims ---


def check_c1(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    nom = nominal(ev)
    os_ = metric(nom, "overshoot_pct")
    if nom.verdict == NO_VERDICT:
        raise Missing(f"'{nom.label}' has no stored run verdict (a file from before verdicts)")
    a, b = os_ <= C1_MAX_OVERSHOOT, nom.verdict == C1_VERDICT
    nums = {"nlc_overshoot_pct": _r(os_), "nlc_verdict": nom.verdict}
    detail = (
        f"NLC ('{nom.label}') overshoot {_pct(os_)} <= {C1_MAX_OVERSHOOT} % [{_ok(a)}]; "
        f"run verdict '{nom.verdict}' is '{C1_VERDICT}' [{_ok(b)}]"
    )
    return a and b, nums, detail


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
        f"PID overshoot {_pct(os_p)} > NLC {_pct(os_n)} + {C2_MIN_EXCESS:g} points "
        f"[{_ok(a)}]; PID |e_ss| {ss:.3f} % of the step <= {C2_MAX_SS_ERROR:g} % [{_ok(b)}]"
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
    lag = (metric(lsfi, "lag_s"), metric(nlc, "lag_s"))
    settle = (metric(lsfi, "settling_time_s"), metric(nlc, "settling_time_s"))
    travel = (metric(lsfi, "max_travel_mm"), metric(nlc, "max_travel_mm"))
    rr = ref_rise(ev, nlc)
    margin = C4_MIN_LAG_EXCESS * rr
    a = lag[0] > lag[1] + margin
    b = settle[0] >= C4_MIN_SETTLING_RATIO * settle[1]
    c = travel[0] <= C4_MAX_TRAVEL_RATIO * travel[1]
    nums = {
        "lsfi_lag_s": _r(lag[0]),
        "nlc_lag_s": _r(lag[1]),
        "ref_rise_s": _r(rr),
        "lsfi_settling_s": _r(settle[0]),
        "nlc_settling_s": _r(settle[1]),
        "lsfi_max_travel_mm": _r(travel[0]),
        "nlc_max_travel_mm": _r(travel[1]),
    }
    detail = (
        f"lag LSFI {_ms(lag[0])} > NLC {_ms(lag[1])} + {_frac(C4_MIN_LAG_EXCESS)} of the "
        f"reference's rise {_ms(rr)} = {_ms(lag[1] + margin)} [{_ok(a)}]; settling LSFI "
        f"{_ms(settle[0])} >= {C4_MIN_SETTLING_RATIO:g} x NLC {_ms(settle[1])} [{_ok(b)}]; "
        f"travel LSFI {travel[0]:.3f} <= {C4_MAX_TRAVEL_RATIO:g} x NLC {travel[1]:.3f} mm "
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


def _lag_rises(grid: Sequence[float], lag: Sequence[float]) -> tuple[list[str], list[str]]:
    """(rises beyond the allowance, rises within it) of the lag between neighbours; the
    allowance is 5 % of the lower k_o's lag or 0.05 ms, whichever is larger."""
    beyond, within = [], []
    for k0, k1, l0, l1 in zip(grid, grid[1:], lag, lag[1:], strict=False):
        allowance = max(C6_LAG_REL_ALLOWANCE * abs(l0), C6_LAG_ABS_ALLOWANCE)
        if l1 > l0:
            text = f"{k0:g}->{k1:g} {1e3 * (l1 - l0):+.2f} ms"
            (beyond if l1 > l0 + allowance else within).append(text)
    return beyond, within


def _current_falls(grid: Sequence[float], peak: Sequence[float]) -> tuple[list[str], list[str]]:
    """(falls beyond the 5 % allowance, falls within it) of the peak current."""
    beyond, within = [], []
    for k0, k1, p0, p1 in zip(grid, grid[1:], peak, peak[1:], strict=False):
        if p1 < p0:
            text = f"{k0:g}->{k1:g} {100 * (p1 / p0 - 1):+.1f} %"
            (beyond if p1 < (1 - C6_CURRENT_ALLOWANCE) * p0 else within).append(text)
    return beyond, within


def _ok_unless(beyond: Sequence[str], within: Sequence[str]) -> str:
    """'FAILS: <the steps beyond the allowance>', or 'ok' (naming the steps against the
    trend that the allowance admitted, if any)."""
    if beyond:
        return "FAILS: " + ", ".join(beyond)
    return "ok" if not within else "ok, within the allowance: " + ", ".join(within)


def check_c6(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    runs = [by_value(ev, "ko", KO_KEY, k) for k in C6_KO_GRID]
    lag = [metric(r, "lag_s") for r in runs]
    peak = [metric(r, "peak_current_mA") for r in runs]
    (rises, rises_ok), (falls, falls_ok) = (
        _lag_rises(C6_KO_GRID, lag),
        _current_falls(C6_KO_GRID, peak),
    )
    c = peak[-1] >= peak[0]
    drop = lag[0] - lag[-1]
    d = drop >= C6_MIN_LAG_DROP
    lo, hi = f"{C6_KO_GRID[0]:g}", f"{C6_KO_GRID[-1]:g}"
    nums = {
        **{f"lag_s@{k:g}": _r(v) for k, v in zip(C6_KO_GRID, lag, strict=True)},
        **{f"peak_current_mA@{k:g}": _r(v) for k, v in zip(C6_KO_GRID, peak, strict=True)},
        f"lag_drop_s_{lo}_to_{hi}": _r(drop),
    }
    grid = "/".join(f"{k:g}" for k in C6_KO_GRID)
    detail = (
        f"k_o {grid}: lag [ms] {' '.join(f'{1e3 * v:.2f}' for v in lag)} non-increasing "
        f"(allowance {_frac(C6_LAG_REL_ALLOWANCE)} or {1e3 * C6_LAG_ABS_ALLOWANCE:g} ms between "
        f"neighbours) [{_ok_unless(rises, rises_ok)}]; peak current [mA] "
        f"{' '.join(f'{v:.3f}' for v in peak)} non-decreasing (allowance "
        f"{_frac(C6_CURRENT_ALLOWANCE)}) [{_ok_unless(falls, falls_ok)}]; "
        f"current({hi}) {peak[-1]:.3f} >= current({lo}) {peak[0]:.3f} mA [{_ok(c)}]; "
        f"lag({lo}) - lag({hi}) = {_ms(drop)} >= "
        f"{_ms(C6_MIN_LAG_DROP)} [{_ok(d)}]"
    )
    return not rises and not falls and c and d, nums, detail


def _branch(a: bool, b: bool, names: tuple[str, str]) -> str:
    """Which branch of 'a or b' held, in words."""
    if a and b:
        return "both branches hold"
    if a or b:
        return f"the {names[0] if a else names[1]} branch holds"
    return "neither branch holds"


def _lowest_high_ko(ev: Evidence) -> RunRecord:
    lowest = C7_HIGH_KO * (1 - MATCH_RTOL)
    high = [
        r for r in _group(ev, "ko") if _finite(r.params.get(KO_KEY)) and r.params[KO_KEY] >= lowest
    ]
    if not high:
        raise Missing(f"group 'ko{ev.suffix}' has no k_o >= {C7_HIGH_KO:g}")
    return min(high, key=lambda r: r.params[KO_KEY])


def check_c7(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    try:
        nom = by_value(ev, "ko", KO_KEY, NOMINAL_KO)
    except Missing:
        nom = nominal(ev)
    os_nom = metric(nom, "overshoot_pct")
    hi = _lowest_high_ko(ev)
    os_hi, osc = metric(hi, "overshoot_pct"), metric(hi, "oscillates")
    exits = metric(hi, "band_exits")
    a = os_nom <= C7_MAX_NOMINAL_OVERSHOOT
    b1, b2 = os_hi > C7_MIN_OVERSHOOT, osc >= 1.0
    k = hi.params[KO_KEY]
    nums = {
        f"overshoot_pct@{NOMINAL_KO:g}": _r(os_nom),
        f"overshoot_pct@{k:g}": _r(os_hi),
        f"oscillates@{k:g}": osc,
        f"band_exits@{k:g}": exits,
    }
    detail = (
        f"overshoot at {NOMINAL_KO:g}: {_pct(os_nom)} <= {C7_MAX_NOMINAL_OVERSHOOT:g} % "
        f"[{_ok(a)}]; at {k:g}{_run_verdict(hi)}: overshoot {_pct(os_hi)} > "
        f"{C7_MIN_OVERSHOOT:g} % [{_ok(b1)}] or oscillates ({exits:g} exits from the 2 % "
        f"band, oscillates = {osc:g}) [{_ok(b2)}]: {_branch(b1, b2, ('overshoot', 'oscillates'))}"
        f" [{_ok(b1 or b2)}]"
    )
    return a and (b1 or b2), nums, detail


def _mismatch(ev: Evidence, group: str, key: str, f: float) -> tuple[RunRecord, RunRecord]:
    return by_factor(ev, group, key, f), group_nominal(ev, group, key)


def check_c8(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    low, nom = _mismatch(ev, "beta_e", BETA_KEY, C8_FACTOR)
    os_, lag, lag_n = metric(low, "overshoot_pct"), metric(low, "lag_s"), metric(nom, "lag_s")
    pk, pk_n = metric(low, "peak_current_mA"), metric(nom, "peak_current_mA")
    a, b, c = os_ > C8_MIN_OVERSHOOT, lag < lag_n, pk >= C8_MIN_CURRENT_RATIO * pk_n
    nums = {
        "overshoot_pct": _r(os_),
        "lag_s": _r(lag),
        "nominal_lag_s": _r(lag_n),
        "peak_current_mA": _r(pk),
        "nominal_peak_current_mA": _r(pk_n),
    }
    detail = (
        f"beta_e x {C8_FACTOR:g}{_run_verdict(low)}: overshoot {_pct(os_)} > "
        f"{C8_MIN_OVERSHOOT:g} % [{_ok(a)}]; lag {_ms(lag)} < nominal {_ms(lag_n)} [{_ok(b)}]; "
        f"peak current {pk:.3f} >= {C8_MIN_CURRENT_RATIO:g} x nominal {pk_n:.3f} mA "
        f"(ratio {pk / pk_n:.2f}) [{_ok(c)}]"
    )
    return a and b and c, nums, detail


def _near_nominal(
    ev: Evidence, group: str, key: str, f: float, lag_tol: float, points: float
) -> tuple[bool, dict[str, Any], str]:
    """Lag within ``lag_tol`` x the reference's rise of nominal, overshoot <= nominal +
    ``points``, at factor ``f`` of ``key`` in ``group``."""
    run, nom = _mismatch(ev, group, key, f)
    lag, lag_n = metric(run, "lag_s"), metric(nom, "lag_s")
    os_, os_n = metric(run, "overshoot_pct"), metric(nom, "overshoot_pct")
    rr = ref_rise(ev, nom)
    tol, dev = lag_tol * rr, abs(lag - lag_n)
    a, b = dev <= tol, os_ <= os_n + points
    name = key.split(".")[-1]
    nums = {
        f"{name}x{f:g}_lag_s": _r(lag),
        "nominal_lag_s": _r(lag_n),
        "ref_rise_s": _r(rr),
        f"{name}x{f:g}_overshoot_pct": _r(os_),
        "nominal_overshoot_pct": _r(os_n),
    }
    detail = (
        f"{name} x {f:g}{_run_verdict(run)}: lag {_ms(lag)} vs nominal {_ms(lag_n)}, "
        f"|difference| {_ms(dev)} <= {_ms(tol)} ({_frac(lag_tol)} of the reference's rise "
        f"{_ms(rr)}) [{_ok(a)}]; overshoot {_pct(os_)} <= nominal {_pct(os_n)} + {points:g} "
        f"point [{_ok(b)}]"
    )
    return a and b, nums, detail


def check_c9(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    ab, nums, detail = _near_nominal(
        ev, "beta_e", BETA_KEY, C9_FACTOR, C9_LAG_TOL, C9_OVERSHOOT_POINTS
    )
    slow, nom = _mismatch(ev, "beta_e", BETA_KEY, C9_SLOW_FACTOR)
    lag, lag_n = metric(slow, "lag_s"), metric(nom, "lag_s")
    c = lag > lag_n
    nums[f"beta_ex{C9_SLOW_FACTOR:g}_lag_s"] = _r(lag)
    detail += (
        f"; beta_e x {C9_SLOW_FACTOR:g}{_run_verdict(slow)}: lag {_ms(lag)} > nominal "
        f"{_ms(lag_n)} [{_ok(c)}]"
    )
    return ab and c, nums, detail


def check_c10(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    low = by_factor(ev, "cv", CV_KEY, C10_LOW)
    os_low = metric(low, "overshoot_pct")
    a = os_low > C10_MIN_OVERSHOOT
    bc, nums, detail = _near_nominal(ev, "cv", CV_KEY, C10_HIGH, C10_LAG_TOL, C10_OVERSHOOT_POINTS)
    nums = {f"Cvx{C10_LOW:g}_overshoot_pct": _r(os_low), **nums}
    detail = (
        f"Cv x {C10_LOW:g}{_run_verdict(low)}: overshoot {_pct(os_low)} > "
        f"{C10_MIN_OVERSHOOT:g} % [{_ok(a)}]; " + detail
    )
    return a and bc, nums, detail


def check_c11(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    cv_r = by_factor(ev, "cv", CV_KEY, C11_FACTOR)
    be_r = by_factor(ev, "beta_e", BETA_KEY, C11_FACTOR)
    os_cv, os_be = metric(cv_r, "overshoot_pct"), metric(be_r, "overshoot_pct")
    me_cv, me_be = metric(cv_r, "max_error_N"), metric(be_r, "max_error_N")
    a, b = os_cv >= os_be, me_cv >= me_be
    f = f"{C11_FACTOR:g}"
    nums = {
        f"Cvx{f}_overshoot_pct": _r(os_cv),
        f"beta_ex{f}_overshoot_pct": _r(os_be),
        f"Cvx{f}_max_error_N": _r(me_cv),
        f"beta_ex{f}_max_error_N": _r(me_be),
    }
    detail = (
        f"overshoot at Cv x {f} {_pct(os_cv)} >= at beta_e x {f} {_pct(os_be)} [{_ok(a)}]; "
        f"max |error| during the transition at Cv x {f} {me_cv:.1f} N >= at beta_e x {f} "
        f"{me_be:.1f} N [{_ok(b)}]"
    )
    return a and b, nums, detail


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
        raise Missing(f"group 'cl{ev.suffix}' has no C_L at {_frac(C12_HIGH_FACTOR)} of nominal")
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
        f"within {100 * dev:.1f} % of nominal <= {_frac(C12_CURRENT_TOL)} [{_ok(c)}]"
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
    """Integration tolerance (overshoot [points], lag [s], source) for C13.

    From group ``integrator_check``: the largest |rk4 - reference| of the overshoot and the
    lag (application and removal) over its reference-integrator runs, each paired with its
    rk4 run (the same params, else the nominal run), floored at `C13_OVERSHOOT_FLOOR` and
    `C13_LAG_FLOOR`; without that group, `C13_OVERSHOOT_TOL` and `C13_LAG_TOL`.
    """
    recs = ev.groups.get("integrator_check", ())
    refs = [r for r in recs if _integrator(ev, r) == "reference"]
    if not refs:
        return C13_OVERSHOOT_TOL, C13_LAG_TOL, "default constants (no integrator_check group)"
    d_os, d_lag = 0.0, 0.0
    try:
        for ref in refs:
            rk4 = _rk4_partner(ev, recs, ref)
            d_os = max(d_os, _diff(rk4, ref, "overshoot_pct"))
            d_lag = max(d_lag, _diff(rk4, ref, "lag_s"))
    except Missing as exc:
        return C13_OVERSHOOT_TOL, C13_LAG_TOL, f"default constants (integrator_check: {exc})"
    source = (
        f"integrator_check{ev.suffix}: max |rk4 - reference| {d_os:.2g} points, "
        f"{1e3 * d_lag:.2g} ms over {len(refs)} run(s), floored at {C13_OVERSHOOT_FLOOR:g} "
        f"points, {1e3 * C13_LAG_FLOOR:g} ms"
    )
    return max(d_os, C13_OVERSHOOT_FLOOR), max(d_lag, C13_LAG_FLOOR), source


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
    tol_os, tol_lag, source = tolerance(ev)

    def asym(r: RunRecord) -> tuple[float, float]:
        return (
            abs(metric(r, "overshoot_pct") - metric(r, "overshoot_pct_down")),
            abs(metric(r, "lag_s") - metric(r, "lag_s_down")),
        )

    (o1, l1), (o0, l0) = asym(per), asym(eq)
    a_os, a_lag = o1 > tol_os, l1 > tol_lag
    b_os, b_lag = o0 <= tol_os, l0 <= tol_lag
    nums = {
        "per_port_overshoot_asym_pts": _r(o1),
        "per_port_lag_asym_s": _r(l1),
        "equal_port_overshoot_asym_pts": _r(o0),
        "equal_port_lag_asym_s": _r(l0),
        "tol_overshoot_pts": _r(tol_os),
        "tol_lag_s": _r(tol_lag),
        "tolerance": source,
    }
    detail = (
        f"tolerance {tol_os:.4f} points, {1e3 * tol_lag:.4f} ms ({source}); per-port ports: "
        f"|OS - OS_down| {o1:.4f} points > tol [{_ok(a_os)}] or |lag - lag_down| "
        f"{1e3 * l1:.4f} ms > tol [{_ok(a_lag)}]: {_branch(a_os, a_lag, ('overshoot', 'lag'))}"
        f" [{_ok(a_os or a_lag)}]; equal ports: {o0:.4f} points <= tol [{_ok(b_os)}] and "
        f"{1e3 * l0:.4f} ms <= tol [{_ok(b_lag)}]"
    )
    return (a_os or a_lag) and b_os and b_lag, nums, detail


# --- C14: the PID's integral gain ---


def _ki_factor(ev: Evidence, rec: RunRecord, tuned: RunRecord) -> float | None:
    """A PID run's factor on the integral gain: its stored scale, else Ki / the tuned Ki."""
    given = rec.given.get(KI_KEY)
    if isinstance(given, dict) and _finite(given.get("scale")):
        return float(given["scale"])
    ki = rec.params.get(KI_KEY)
    base = ev.cases.get(tuned.run_id, CaseInfo()).values.get(KI_KEY)
    if _finite(ki) and _finite(base) and base != 0:
        return float(ki) / float(base)
    return None


def _all_else_equal(ev: Evidence, a: RunRecord, b: RunRecord) -> str:
    """'' if the controller values of two runs agree except Ki (and their steps agree),
    else the first key that differs; 'not checked' without case values."""
    ca, cb = ev.cases.get(a.run_id, CaseInfo()), ev.cases.get(b.run_id, CaseInfo())
    if not ca.values or not cb.values:
        return "not checked (no case values)"
    for key in sorted((set(ca.values) | set(cb.values)) - {KI_KEY}):
        va, vb = ca.values.get(key, math.nan), cb.values.get(key, math.nan)
        if not _close(va, vb):
            raise Missing(f"'{a.label}' differs from '{b.label}' in {key}, not only in Ki")
    if _finite(ca.step_N) and _finite(cb.step_N) and not _close(ca.step_N, cb.step_N):
        raise Missing(f"'{a.label}' and '{b.label}' have different steps")
    return "ok"


def low_ki_pid(ev: Evidence, tuned: RunRecord) -> RunRecord:
    """The PID run of ``pid_ki`` (or ``comparison``) at integral gain x `C14_KI_FACTOR`."""
    for group in ("pid_ki", "comparison"):
        for r in ev.groups.get(group, ()):
            f = _ki_factor(ev, r, tuned) if r.controller == "pid" and r is not tuned else None
            if f is not None and _close(f, C14_KI_FACTOR):
                return r
    raise Missing(f"no PID run with Ki x {C14_KI_FACTOR:g} (group pid_ki{ev.suffix})")


def check_c14(ev: Evidence) -> tuple[bool, dict[str, Any], str]:
    tuned = by_controller(ev, "pid")
    low = low_ki_pid(ev, tuned)
    same = _all_else_equal(ev, low, tuned)
    os_l, os_t = metric(low, "overshoot_pct"), metric(tuned, "overshoot_pct")
    e_l, e_t = abs(metric(low, "steady_state_error_N")), abs(metric(tuned, "steady_state_error_N"))
    p_l, p_t = ss_error_pct(ev, low), ss_error_pct(ev, tuned)
    a, b = os_l < os_t, e_l > e_t
    nums = {
        "low_ki_overshoot_pct": _r(os_l),
        "tuned_overshoot_pct": _r(os_t),
        "low_ki_ss_error_N": _r(e_l),
        "tuned_ss_error_N": _r(e_t),
    }
    detail = (
        f"PID Ki x {C14_KI_FACTOR:g}{_run_verdict(low)} (all else equal: {same}): overshoot "
        f"{_pct(os_l)} < tuned PID {_pct(os_t)} [{_ok(a)}]; |e_ss| {e_l:.3g} N "
        f"({p_l:.3f} % of the step) > tuned PID {e_t:.3g} N ({p_t:.3f} %) [{_ok(b)}]"
    )
    return a and b, nums, detail


CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec(
        "C1",
        "4",
        "The nominal NLC does not overshoot.",
        "NLC overshoot <= 2 %, verdict ok",
        check_c1,
    ),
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
        "LSFI lag > NLC lag + 25 % of the reference's 10-90 % rise (11 ms), and LSFI 2 "
        "% settling time >= 1.25 x NLC's; LSFI max travel <= 1.01 x NLC's",
        check_c4,
    ),
    ClaimSpec(
        "C5",
        "4",
        "The NLC is best overall on lag, settling, overshoot and current together.",
        "NLC settling time is the smallest of the three, and NLC peak current < PID peak current",
        check_c5,
    ),
    ClaimSpec(
        "C6",
        "5",
        "Raising k_o shortens the lag and raises the current.",
        "over k_o in {250, 500, 750, 1000, 1500}: lag non-increasing (allowance 5 % or "
        "0.05 ms between neighbours), peak current non-decreasing (5 % allowance "
        "between neighbours) and current(1500) >= current(250); lag(250) - lag(1500) "
        ">= 1 ms (one sampling period)",
        check_c6,
    ),
    ClaimSpec(
        "C7",
        "5",
        "Above about k_o = 1500 the response overshoots and oscillates.",
        "overshoot at k_o = 750 <= 2 %; at the lowest k_o >= 1500 in the sweep, "
        "overshoot > 5 % or it oscillates (as defined above)",
        check_c7,
    ),
    ClaimSpec(
        "C8",
        "6",
        "A lower beta_e in the controller is faster and overshoots at -25 %; the "
        "current peak rises steeply.",
        "beta_e x 0.75: overshoot > 2 %, lag < nominal lag, peak current >= 1.5 x nominal",
        check_c8,
    ),
    ClaimSpec(
        "C9",
        "6",
        "A higher beta_e is gentler and +25 % is virtually nominal.",
        "beta_e x 1.25: lag within 4.4 ms (10 % of the reference's rise) of nominal "
        "and overshoot <= nominal + 1 point; beta_e x 1.5: lag > nominal lag",
        check_c9,
    ),
    ClaimSpec(
        "C10",
        "7",
        "A lower Cv overshoots already at -16 %; +25 % stays near nominal.",
        "Cv x 0.84: overshoot > 2 %; Cv x 1.25: lag within 6.6 ms (15 % of the "
        "reference's rise) of nominal, overshoot <= nominal + 1 point",
        check_c10,
    ),
    ClaimSpec(
        "C11",
        "6, 7",
        "The response is more sensitive to Cv than to beta_e on the low side.",
        "overshoot at Cv x 0.84 >= overshoot at beta_e x 0.84, and max |error| during "
        "the transition at Cv x 0.84 >= that at beta_e x 0.84 (the beta_e grid must "
        "include 0.84)",
        check_c11,
    ),
    ClaimSpec(
        "C12",
        "8",
        "A wrong CL shows as a steady-state force offset, and barely changes the current.",
        "steady-state error strictly monotonic in the controller's CL over its grid "
        "(which includes a negative value and 200 %), error at nominal CL <= 0.5 % of "
        "the step, peak current within 10 % of nominal across the grid",
        check_c12,
    ),
    ClaimSpec(
        "C13",
        "7, 8",
        "Application and removal of the step are not symmetric when the valve ports "
        "differ and the controller averages them.",
        "with the per-port Cv of Table A.1 in the rig, |overshoot - overshoot_down| or "
        "|lag - lag_down| differs by more than the integration tolerance, and the "
        "asymmetry vanishes (within tolerance) when the rig's ports are made equal",
        check_c13,
    ),
    ClaimSpec(
        "C14",
        "4 (text)",
        "Lowering the PID's integral gain reduces its overshoot, at the price of a "
        "steady-state error.",
        "PID with its integral gain x 0.25, all else equal: overshoot < the tuned "
        "PID's, and |steady-state error| > the tuned PID's",
        check_c14,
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


def evaluate_claims(ev: Evidence, onset: Mapping[str, Onset] | None = None) -> list[ClaimResult]:
    """Every claim of `CLAIMS` on one evidence set.

    ``onset`` maps claim-set suffixes to onset gains (``ehbench.store.read_onset``); the
    set's own (``onset[ev.suffix]``), if any, is attached to the results of
    `ONSET_CLAIMS` (a result printed beside them, never part of their verdicts).
    """
    results = [evaluate_claim(spec, ev) for spec in CLAIMS]
    mine = (onset or {}).get(ev.suffix)
    if mine is None:
        return results
    return [replace(r, onset=mine) if r.id in ONSET_CLAIMS else r for r in results]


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
