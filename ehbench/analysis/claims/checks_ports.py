"""C13: the asymmetry of application and removal when the valve ports differ, against an
integration tolerance (measured by ``integrator_check`` or the default constants), with its
thresholds (``docs/claims.md``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ehbench.analysis.claims.evidence import (
    PORT_KEYS,
    CaseInfo,
    Evidence,
    Missing,
    _finite,
    metric,
    nominal,
)
from ehbench.analysis.claims.fmt import _branch, _ok, _r
from ehbench.store import RunRecord

# --- thresholds, exactly as in docs/claims.md ---
C13_OVERSHOOT_TOL = 0.05  #: integration tolerance of the overshoot without a check [points]
C13_LAG_TOL = 1e-4  #: integration tolerance of the lag without a check [s]
C13_OVERSHOOT_FLOOR = 0.01  #: floor of a measured overshoot tolerance [points]
C13_LAG_FLOOR = 1e-5  #: floor of a measured lag tolerance [s]
PORTS_EQUAL_RTOL = 1e-9  #: valve ports count as equal within this relative spread [-]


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
