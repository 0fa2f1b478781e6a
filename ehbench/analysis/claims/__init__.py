"""The paper's claims (``docs/claims.md``, C1..C14, version 2) as pure functions over
stored metrics.

Each claim function takes an :class:`Evidence` (the records of one set of groups, by group
name, with what the claims need from each run's case) and returns a :class:`ClaimResult`:
``holds`` is True or False when the numbers decide it, None when they cannot (a group, a
grid value or a metric is missing, or the run is unstable); ``detail`` prints, for every
sub-test, its own numbers, the test in words and its own ``[ok]`` or ``[FAILS]`` (an
"or" says which branch held). The thresholds are the constants of the check modules,
exactly as in ``docs/claims.md``; they are never adjusted to the data.

The package, bottom up (each module imports only those before it):

- :mod:`~ehbench.analysis.claims.evidence`: :class:`CaseInfo`, :class:`Evidence`,
  :class:`Missing`, the look-ups over records and the shared constants (keys, Table A.1);
- :mod:`~ehbench.analysis.claims.fmt`: the formatting of the ``detail`` texts;
- :mod:`~ehbench.analysis.claims.sets`: claim groups, set suffixes, variants, `split_sets`;
- :mod:`~ehbench.analysis.claims.checks_fig4` (C1-C5, C14),
  :mod:`~ehbench.analysis.claims.checks_sweeps` (C6-C12),
  :mod:`~ehbench.analysis.claims.checks_ports` (C13): the checks and their thresholds;
- :mod:`~ehbench.analysis.claims.table`: `CLAIMS`, :class:`ClaimResult`,
  `evaluate_claim`, `evaluate_claims`, `counts`.

This module re-exports every public name of them.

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

from ehbench.analysis.claims.checks_fig4 import (
    C1_MAX_OVERSHOOT,
    C1_VERDICT,
    C2_MAX_SS_ERROR,
    C2_MIN_EXCESS,
    C4_MAX_TRAVEL_RATIO,
    C4_MIN_LAG_EXCESS,
    C4_MIN_SETTLING_RATIO,
    C14_KI_FACTOR,
    check_c1,
    check_c2,
    check_c3,
    check_c4,
    check_c5,
    check_c14,
    low_ki_pid,
)
from ehbench.analysis.claims.checks_ports import (
    C13_LAG_FLOOR,
    C13_LAG_TOL,
    C13_OVERSHOOT_FLOOR,
    C13_OVERSHOOT_TOL,
    PORTS_EQUAL_RTOL,
    check_c13,
    ports_pair,
    tolerance,
)
from ehbench.analysis.claims.checks_sweeps import (
    C6_CURRENT_ALLOWANCE,
    C6_KO_GRID,
    C6_LAG_ABS_ALLOWANCE,
    C6_LAG_REL_ALLOWANCE,
    C6_MIN_LAG_DROP,
    C7_HIGH_KO,
    C7_MAX_NOMINAL_OVERSHOOT,
    C7_MIN_OVERSHOOT,
    C8_FACTOR,
    C8_MIN_CURRENT_RATIO,
    C8_MIN_OVERSHOOT,
    C9_FACTOR,
    C9_LAG_TOL,
    C9_OVERSHOOT_POINTS,
    C9_SLOW_FACTOR,
    C10_HIGH,
    C10_LAG_TOL,
    C10_LOW,
    C10_MIN_OVERSHOOT,
    C10_OVERSHOOT_POINTS,
    C11_FACTOR,
    C12_CURRENT_TOL,
    C12_HIGH_FACTOR,
    C12_MAX_NOMINAL_ERROR,
    check_c6,
    check_c7,
    check_c8,
    check_c9,
    check_c10,
    check_c11,
    check_c12,
)
from ehbench.analysis.claims.evidence import (
    BETA_KEY,
    CL_KEY,
    CV_KEY,
    KI_KEY,
    KO_KEY,
    MATCH_RTOL,
    NOMINAL_KO,
    PORT_KEYS,
    TABLE_A1,
    CaseInfo,
    Evidence,
    Missing,
    base_value,
    by_controller,
    by_factor,
    by_value,
    factor,
    group_nominal,
    metric,
    nominal,
    nominal_or_none,
    ref_rise,
    ss_error_pct,
)
from ehbench.analysis.claims.sets import (
    CLAIM_GROUPS,
    SET_SUFFIXES,
    VARIANT_SEP,
    is_variant,
    parse_set,
    split_sets,
)
from ehbench.analysis.claims.table import (
    CLAIMS,
    ONSET_CLAIMS,
    ClaimResult,
    ClaimSpec,
    Onset,
    counts,
    evaluate_claim,
    evaluate_claims,
)

__all__ = [
    "BETA_KEY",
    "C10_HIGH",
    "C10_LAG_TOL",
    "C10_LOW",
    "C10_MIN_OVERSHOOT",
    "C10_OVERSHOOT_POINTS",
    "C11_FACTOR",
    "C12_CURRENT_TOL",
    "C12_HIGH_FACTOR",
    "C12_MAX_NOMINAL_ERROR",
    "C13_LAG_FLOOR",
    "C13_LAG_TOL",
    "C13_OVERSHOOT_FLOOR",
    "C13_OVERSHOOT_TOL",
    "C14_KI_FACTOR",
    "C1_MAX_OVERSHOOT",
    "C1_VERDICT",
    "C2_MAX_SS_ERROR",
    "C2_MIN_EXCESS",
    "C4_MAX_TRAVEL_RATIO",
    "C4_MIN_LAG_EXCESS",
    "C4_MIN_SETTLING_RATIO",
    "C6_CURRENT_ALLOWANCE",
    "C6_KO_GRID",
    "C6_LAG_ABS_ALLOWANCE",
    "C6_LAG_REL_ALLOWANCE",
    "C6_MIN_LAG_DROP",
    "C7_HIGH_KO",
    "C7_MAX_NOMINAL_OVERSHOOT",
    "C7_MIN_OVERSHOOT",
    "C8_FACTOR",
    "C8_MIN_CURRENT_RATIO",
    "C8_MIN_OVERSHOOT",
    "C9_FACTOR",
    "C9_LAG_TOL",
    "C9_OVERSHOOT_POINTS",
    "C9_SLOW_FACTOR",
    "CLAIMS",
    "CLAIM_GROUPS",
    "CL_KEY",
    "CV_KEY",
    "CaseInfo",
    "ClaimResult",
    "ClaimSpec",
    "Evidence",
    "KI_KEY",
    "KO_KEY",
    "MATCH_RTOL",
    "Missing",
    "NOMINAL_KO",
    "ONSET_CLAIMS",
    "Onset",
    "PORTS_EQUAL_RTOL",
    "PORT_KEYS",
    "SET_SUFFIXES",
    "TABLE_A1",
    "VARIANT_SEP",
    "base_value",
    "by_controller",
    "by_factor",
    "by_value",
    "check_c1",
    "check_c10",
    "check_c11",
    "check_c12",
    "check_c13",
    "check_c14",
    "check_c2",
    "check_c3",
    "check_c4",
    "check_c5",
    "check_c6",
    "check_c7",
    "check_c8",
    "check_c9",
    "counts",
    "evaluate_claim",
    "evaluate_claims",
    "factor",
    "group_nominal",
    "is_variant",
    "low_ki_pid",
    "metric",
    "nominal",
    "nominal_or_none",
    "parse_set",
    "ports_pair",
    "ref_rise",
    "split_sets",
    "ss_error_pct",
    "tolerance",
]
