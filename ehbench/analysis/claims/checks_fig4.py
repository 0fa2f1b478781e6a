"""The claims of figure 4 (C1-C5, the comparison of NLC, PID and LSFI) and C14 (the PID's
integral gain, in the text of figure 4), with their thresholds (``docs/claims.md``)."""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping
from typing import Any

from ehbench.analysis.claims.evidence import (
    KI_KEY,
    CaseInfo,
    Evidence,
    Missing,
    _close,
    _finite,
    by_controller,
    metric,
    nominal,
    ref_rise,
    ss_error_pct,
)
from ehbench.analysis.claims.fmt import _frac, _mm, _ms, _ok, _pct, _r, _run_verdict
from ehbench.store import NO_VERDICT, RunRecord

# --- thresholds, exactly as in docs/claims.md ---
C1_MAX_OVERSHOOT = 2.0  #: NLC overshoot at most [%]
C1_VERDICT = "ok"  #: the nominal NLC's run verdict must be this
C2_MIN_EXCESS = 3.0  #: PID overshoot above NLC's by more than [points of %]
C2_MAX_SS_ERROR = 1.0  #: PID steady-state error at most [% of the step]
C4_MIN_LAG_EXCESS = 0.25  #: LSFI lag above NLC's by more than [fraction of the ref's rise]
C4_MIN_SETTLING_RATIO = 1.25  #: LSFI settling time at least this times NLC's [-]
C4_MAX_TRAVEL_RATIO = 1.01  #: LSFI max travel at most this times NLC's [-]
C14_KI_FACTOR = 0.25  #: the PID's integral gain factor of C14 [-]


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
