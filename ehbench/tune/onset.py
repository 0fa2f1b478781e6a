"""The onset gain k_onset: the smallest NLC gain k_o whose run is not clean (docs/onset.md).

A gain *meets the criterion* if its run overshoots by more than ``OVERSHOOT_LIMIT_PCT``
(transient ``overshoot_pct`` of the application step), oscillates (``oscillates`` = 1) or
has a verdict other than ``ok``. :func:`bracket_and_bisect` finds the threshold of any such
predicate (a pure function, no simulation): bracket from ``K_START`` by doubling (or by
halving if ``K_START`` already meets it), then geometric bisection until the relative width
``k_hi / k_lo - 1 <= REL_TOL``. The criterion is assumed monotonic in k_o (once met, met
at every higher gain); it is checked at the bracket ends only. :func:`find_onset` applies
it to a template :class:`~ehbench.sim.case.Case`, changing only ``controller.k_o``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

from ehbench.core.errors import EhbenchError
from ehbench.sim.case import Case
from ehbench.sim.evaluate import evaluate
from ehbench.sim.verdict import OK, run_verdict

OVERSHOOT_LIMIT_PCT = 2.0  #: overshoot beyond this [%] of the step meets the criterion
K_START = 750.0  #: the nominal gain, where the search starts [1/s]
K_MAX = 1e5  #: doubling stops here: no onset below it gives k_onset = inf [1/s]
K_MIN = 1.0  #: halving stops here [1/s]
REL_TOL = 0.01  #: final bracket: k_hi / k_lo - 1 <= 1 % [-]
CRITERION = (
    f"overshoot_pct > {OVERSHOOT_LIMIT_PCT:g} % or oscillates = 1 (application step) "
    "or verdict not ok"
)


class OnsetError(EhbenchError):
    """A spec or case the onset search cannot work on (no ko group, not an NLC, ...)."""


@dataclass(frozen=True)
class Probe:
    """One evaluated gain: what the criterion reads of its run."""

    k_o: float  #: gain [1/s]
    overshoot_pct: float  #: transient overshoot of the application step [%]
    oscillates: float  #: 1.0 / 0.0 (application step)
    verdict: str  #: run verdict

    @property
    def meets(self) -> bool:
        """Whether this run meets the onset criterion (module docstring)."""
        return (
            self.overshoot_pct > OVERSHOOT_LIMIT_PCT or self.oscillates == 1.0 or self.verdict != OK
        )


@dataclass(frozen=True)
class Bracket:
    """The outcome of :func:`bracket_and_bisect`."""

    k_onset: float  #: geometric midpoint of the final bracket (inf: none below k_max) [1/s]
    k_lo: float  #: largest gain found clean (0: none down to k_min) [1/s]
    k_hi: float  #: smallest gain found meeting the criterion (inf: none) [1/s]
    n_evals: int  #: evaluations of the predicate (each gain once)
    downward: bool  #: whether k_start met the criterion and the search went down
    note: str  #: "" or what was unusual ("no onset below 1e5 1/s", ...)
    k_start: float = K_START  #: where the search started [1/s]


def bracket_and_bisect(
    meets: Callable[[float], bool],
    k_start: float = K_START,
    k_max: float = K_MAX,
    k_min: float = K_MIN,
    rel_tol: float = REL_TOL,
) -> Bracket:
    """The smallest k with ``meets(k)``, by bracketing and geometric bisection.

    Parameters
    ----------
    meets : callable
        ``meets(k) -> bool``, assumed monotonic (False below a threshold, True above);
        called once per gain tried.
    k_start : float
        First gain [1/s]; the lower end if it does not meet the criterion.
    k_max, k_min : float
        Limits of the doubling (clipped to ``k_max``) and of the halving [1/s].
    rel_tol : float
        Final relative width ``k_hi / k_lo - 1`` [-].

    Returns
    -------
    Bracket
    """
    n = 1
    if not meets(k_start):
        lo, hi, downward = k_start, math.inf, False
        while hi == math.inf and lo < k_max:
            k = min(2.0 * lo, k_max)
            n += 1
            lo, hi = (lo, k) if meets(k) else (k, hi)
        if hi == math.inf:
            return Bracket(math.inf, lo, hi, n, False, f"no onset below {k_max:g} 1/s", k_start)
    else:
        lo, hi, downward = 0.0, k_start, True
        while lo == 0.0 and hi > k_min:
            k = max(0.5 * hi, k_min)
            n += 1
            lo, hi = (0.0, k) if meets(k) else (k, hi)
        if lo == 0.0:
            return Bracket(0.0, 0.0, hi, n, True, f"onset at or below {k_min:g} 1/s", k_start)
    while hi / lo - 1.0 > rel_tol:
        k = math.sqrt(lo * hi)
        n += 1
        lo, hi = (lo, k) if meets(k) else (k, hi)
    note = f"k_o = {k_start:g} 1/s already meets the criterion: searched downward" * downward
    return Bracket(math.sqrt(lo * hi), lo, hi, n, downward, note, k_start)


def with_gain(template: Case, k_o: float) -> Case:
    """The template with only ``controller.k_o`` changed (and a label that says so)."""
    controller = dataclasses.replace(template.controller, k_o=float(k_o))
    return dataclasses.replace(template, controller=controller, label=f"onset k_o={k_o:.6g}")


def probe(template: Case, k_o: float) -> Probe:
    """Simulate the template at gain ``k_o`` [1/s] and read the criterion's inputs."""
    case = with_gain(template, k_o)
    traj, m = evaluate(case)
    return Probe(float(k_o), m["overshoot_pct"], m["oscillates"], run_verdict(traj, case))


@dataclass(frozen=True)
class OnsetSearch:
    """The onset of one template: the bracket and the probes at its ends."""

    bracket: Bracket
    lo: Probe | None  #: the run at k_lo (None if k_lo = 0)
    hi: Probe | None  #: the run at k_hi (None if k_hi = inf)
    template_run_id: str  #: run id of the template at k_start
    criterion: str = CRITERION

    def fields(self) -> dict[str, object]:
        """The fields of the store's ``OnsetResult`` (but suffix and group), by name."""
        b = self.bracket
        out: dict[str, object] = {
            "k_onset": b.k_onset, "k_lo": b.k_lo, "k_hi": b.k_hi, "criterion": self.criterion,
            "n_runs": b.n_evals, "k_start": b.k_start, "downward": b.downward, "note": b.note,
            "template_run_id": self.template_run_id,
        }  # fmt: skip
        for end, p in (("lo", self.lo), ("hi", self.hi)):
            if p is not None:
                out[f"overshoot_{end}_pct"] = p.overshoot_pct
                out[f"oscillates_{end}"] = p.oscillates
                out[f"verdict_{end}"] = p.verdict
        return out


def check_template(template: Case) -> None:
    """OnsetError unless the template is an NLC case (it has a ``k_o`` to vary)."""
    if template.controller_kind != "nlc":
        raise OnsetError(
            f"the onset gain is defined for the NLC (kind nlc), not {template.controller_kind!r}"
        )


def find_onset(
    template: Case,
    k_start: float = K_START,
    k_max: float = K_MAX,
    rel_tol: float = REL_TOL,
) -> OnsetSearch:
    """k_onset of a template NLC case (docs/onset.md), each gain simulated once.

    Parameters
    ----------
    template : Case
        An NLC case; only its ``controller.k_o`` is changed.
    k_start, k_max : float
        Start of the search and limit of the doubling [1/s].
    rel_tol : float
        Final relative width of the bracket [-].
    """
    check_template(template)
    probes: dict[float, Probe] = {}

    def meets(k: float) -> bool:
        probes[k] = probe(template, k)
        return probes[k].meets

    b = bracket_and_bisect(meets, k_start, k_max, K_MIN, rel_tol)
    run_id = with_gain(template, k_start).run_id()
    return OnsetSearch(b, probes.get(b.k_lo), probes.get(b.k_hi), run_id)


def template_of(cases: list[Case], group: str) -> Case:
    """The one template of a ko group's cases: they must differ in ``controller.k_o`` only.

    Raises OnsetError for an empty group, a non-NLC case or other varied keys.
    """
    if not cases:
        raise OnsetError(f"group {group!r} has no cases")
    for c in cases:
        if c.controller_kind != "nlc":
            raise OnsetError(
                f"group {group!r}: the onset gain is defined for the NLC (kind nlc), "
                f"not {c.controller_kind!r}"
            )
    ids = {with_gain(c, K_START).run_id() for c in cases}
    if len(ids) > 1:
        raise OnsetError(f"group {group!r} varies more than controller.k_o")
    return cases[0]
