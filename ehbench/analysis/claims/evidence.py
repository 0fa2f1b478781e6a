"""What the claims read: the case info of a run, the evidence of one claim set, and the
look-ups over its records (they raise :class:`Missing` when the data cannot decide).

Also the constants the look-ups share with the checks: the nominal k_o, the matching
tolerance of grid values, the Table A.1 fallbacks and the dotted keys of the varied values.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ehbench.analysis.case import apply_event, flatten
from ehbench.store import RunRecord

# --- shared constants, exactly as in docs/claims.md ---
NOMINAL_KO = 750.0  #: k_o of the nominal NLC [1/s]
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
