"""The claim table: the specs C1-C14 (`CLAIMS`, the texts of ``docs/claims.md``), the
verdict of one claim (:class:`ClaimResult`), their evaluation with the onset gain attached to
C7 and C8, and the counts of the verdicts."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

from ehbench.analysis.claims.checks_fig4 import (
    check_c1,
    check_c2,
    check_c3,
    check_c4,
    check_c5,
    check_c14,
)
from ehbench.analysis.claims.checks_ports import check_c13
from ehbench.analysis.claims.checks_sweeps import (
    check_c6,
    check_c7,
    check_c8,
    check_c9,
    check_c10,
    check_c11,
    check_c12,
)
from ehbench.analysis.claims.evidence import Evidence, Missing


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


def counts(results: Sequence[ClaimResult]) -> dict[str, int]:
    """How many hold, do not hold, and are undecided."""
    out = {"holds": 0, "does not hold": 0, "undecided": 0}
    for r in results:
        out[r.verdict] += 1
    return out
