"""The PID family table: each tuning rule's PID (groups ``pid_rules.<rule>``, and
``pid_rules_alt.<rule>`` on the second reference against ``comparison_alt``, written by
``make tune``) with its gains, step metrics, margins and the PID claims C2, C3, C5 and C14
judged with it, all from the stored runs (pure: records in, a Table out).

Each group holds four runs in this order (experiments/make_tuning.py): the nominal PID,
every gain x 2, one extra sample of delay, Ki x 0.25. A margin holds if its run is stable
with at most `MAX_OSCILLATIONS` sign changes on both steps (``ehbench.tune.Criteria``).
C2, C3 and C5 compare with the NLC and LSFI runs of the ``comparison`` group, C14 with the
group's own Ki x 0.25 run, by the thresholds of ``ehbench.analysis.claims``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ehbench.analysis.claims import C2_MAX_SS_ERROR, C2_MIN_EXCESS
from ehbench.report.tables import Table
from ehbench.store import RunRecord

SUFFIXES = ("", "_alt")  #: the nominal reference and the second one (claim sets)
MAX_OSCILLATIONS = 2  #: ehbench.tune.Criteria.max_oscillations
HEADER = (
    "rule", "Kp [mA/kN]", "Ki [mA/(kN s)]", "Kd [mA ms/kN]", "overshoot [%]", "lag [ms]",
    "rise [ms]", "max travel [mm]", "peak abs(i) [mA]", "e_ss [% of step]", "gains x 2",
    "+1 sample delay", "C2", "C3", "C5", "C14 (Ki x 0.25: overshoot, e_ss)",
)  # fmt: skip


def _m(r: RunRecord, key: str) -> float:
    return r.metrics.get(key, math.nan)


def _passes(r: RunRecord) -> bool:
    osc = max(_m(r, "oscillation_count"), _m(r, "oscillation_count_down"))
    return r.status == "ok" and osc <= MAX_OSCILLATIONS


def _margin(r: RunRecord) -> str:
    osc = max(_m(r, "oscillation_count"), _m(r, "oscillation_count_down"))
    word = "holds" if _passes(r) else "fails"
    return f"{word} ({r.status}, {osc:.0f} sign changes)" if r.status == "ok" else \
        f"fails ({r.status})"  # fmt: skip


def _ok(b: bool) -> str:
    return "holds" if b else "fails"


def family_tables(records: Sequence[RunRecord], steps: Mapping[str, float]) -> list[Table]:
    """The table of each reference present: ``pid_rules.*`` against ``comparison``,
    ``pid_rules_alt.*`` against ``comparison_alt``."""
    out = [family_table(records, steps, suffix) for suffix in SUFFIXES]
    return [t for t in out if t is not None]


def family_table(records: Sequence[RunRecord], steps: Mapping[str, float],
                 suffix: str = "") -> Table | None:  # fmt: skip
    """The table, or None if the results hold no ``pid_rules<suffix>.*`` group."""
    prefix = f"pid_rules{suffix}."
    groups: dict[str, list[RunRecord]] = {}
    for r in records:
        if r.study.startswith(prefix):
            groups.setdefault(r.study.removeprefix(prefix), []).append(r)
    if not groups:
        return None
    comp = {r.controller: r for r in records if r.study == f"comparison{suffix}"}
    rows = []
    for rule, recs in groups.items():
        recs = sorted(recs, key=lambda r: r.position)
        if len(recs) != 4:
            continue
        nom, x2, late, low = recs
        step = steps.get(nom.run_id, math.nan)
        ss = 100.0 * abs(_m(nom, "steady_state_error_N")) / step
        os_p = _m(nom, "overshoot_pct")
        c2 = c3 = "-"
        if "nlc" in comp:
            c2 = _ok(os_p > _m(comp["nlc"], "overshoot_pct") + C2_MIN_EXCESS
                     and ss <= C2_MAX_SS_ERROR)  # fmt: skip
        if "nlc" in comp and "lsfi" in comp:
            c3 = _ok(all(_m(nom, k) > max(_m(comp[c], k) for c in ("nlc", "lsfi"))
                         for k in ("max_travel_mm", "peak_current_mA")))  # fmt: skip
        c5 = "-"
        if "nlc" in comp and "lsfi" in comp:
            nlc = comp["nlc"]
            c5 = _ok(_m(nlc, "settling_time_s") < min(_m(nom, "settling_time_s"),
                                                      _m(comp["lsfi"], "settling_time_s"))
                     and _m(nlc, "peak_current_mA") < _m(nom, "peak_current_mA"))  # fmt: skip
        ss_low = abs(_m(low, "steady_state_error_N"))
        c14 = _ok(_m(low, "overshoot_pct") < os_p and ss_low > abs(_m(nom, "steady_state_error_N")))
        c14 += f" ({_m(low, 'overshoot_pct'):.2f} %, {100.0 * ss_low / step:.3f} %)"
        p = nom.params
        rows.append((
            rule,
            f"{1e6 * p['controller.Kp']:.4g}",
            f"{1e6 * p['controller.Ki']:.4g}",
            f"{1e9 * p['controller.Kd']:.4g}",
            f"{os_p:.2f}",
            f"{1e3 * _m(nom, 'lag_s'):.2f}",
            f"{1e3 * _m(nom, 'rise_time_s'):.2f}",
            f"{_m(nom, 'max_travel_mm'):.3f}",
            f"{_m(nom, 'peak_current_mA'):.3f}",
            f"{ss:.3f}",
            _margin(x2),
            _margin(late),
            c2,
            c3,
            c5,
            c14,
        ))  # fmt: skip
    which = "second reference, " if suffix else ""
    return Table(f"PID family: each tuning rule ({which}groups {prefix}*)", HEADER, tuple(rows))
