"""The claims of the sweeps (C6, C7: k_o, figure 5; C8, C9: beta_e, figure 6; C10, C11:
Cv, figures 6 and 7; C12: C_L, figure 8), with their thresholds (``docs/claims.md``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ehbench.analysis.claims.evidence import (
    BETA_KEY,
    CL_KEY,
    CV_KEY,
    KO_KEY,
    MATCH_RTOL,
    NOMINAL_KO,
    Evidence,
    Missing,
    _close,
    _finite,
    _group,
    base_value,
    by_factor,
    by_value,
    group_nominal,
    metric,
    nominal,
    ref_rise,
    ss_error_pct,
)
from ehbench.analysis.claims.fmt import _branch, _frac, _ms, _ok, _pct, _r, _run_verdict
from ehbench.store import RunRecord

# --- thresholds, exactly as in docs/claims.md ---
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
