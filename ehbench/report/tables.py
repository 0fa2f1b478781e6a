"""The report's tables as rows of strings (pure), and their Markdown and CSV forms.

`metric_rows` gives, per study, one row per listed case with the step metrics in display
units (%, ms, mA, mm); `claim_rows` one row per claim. The same rows feed ``metrics.md``,
``claims.md`` and the HTML page, so the three never disagree. ``metrics.csv`` is the full
table in the stored (SI-suffixed) keys, from :func:`ehbench.store.metrics_csv`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ehbench.analysis.claims import C8_FACTOR, NOMINAL_KO, ClaimResult, Onset, counts, is_variant
from ehbench.store import RunRecord, metrics_csv, status_class

__all__ = [
    "Column",
    "METRIC_COLUMNS",
    "Table",
    "calibration_header",
    "calibration_rows",
    "calibration_totals",
    "claim_rows",
    "claims_markdown",
    "onset_note",
    "has_variants",
    "markdown_table",
    "metric_tables",
    "metrics_csv",
    "metrics_markdown",
]


@dataclass(frozen=True)
class Column:
    """A metric column: stored key, header (with unit), scale to display units, format."""

    key: str
    header: str
    scale: float = 1.0
    fmt: str = "{:.3g}"


METRIC_COLUMNS: tuple[Column, ...] = (
    Column("overshoot_pct", "overshoot [%]", 1.0, "{:.2f}"),
    Column("rise_time_s", "rise [ms]", 1e3, "{:.2f}"),
    Column("settling_time_s", "settling [ms]", 1e3, "{:.1f}"),
    Column("ss_error_pct", "e_ss [% of step]", 1.0, "{:+.3f}"),
    Column("peak_current_mA", "peak abs(i) [mA]", 1.0, "{:.3f}"),
    Column("max_travel_mm", "max travel [mm]", 1.0, "{:.3f}"),
    Column("oscillation_count", "sign changes", 1.0, "{:.0f}"),
    Column("overshoot_pct_down", "overshoot down [%]", 1.0, "{:.2f}"),
    Column("rise_time_s_down", "rise down [ms]", 1e3, "{:.2f}"),
    Column("settling_time_s_down", "settling down [ms]", 1e3, "{:.1f}"),
    Column("ss_error_pct_down", "e_ss down [% of step]", 1.0, "{:+.3f}"),
    Column("peak_current_mA_down", "peak abs(i) down [mA]", 1.0, "{:.3f}"),
)
NOT_MEASURED = "-"
NOT_SETTLED = "not settled"


@dataclass(frozen=True)
class Table:
    """A titled table: header and rows of strings; ``status`` per row (for styling)."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    status: tuple[str, ...] = ()


def _value(r: RunRecord, col: Column, step_N: float) -> str:
    if col.key.startswith("ss_error_pct"):
        raw = r.metrics.get(col.key.replace("ss_error_pct", "steady_state_error_N"), math.nan)
        v = 100.0 * raw / step_N if math.isfinite(step_N) and step_N > 0 else math.nan
    else:
        v = r.metrics.get(col.key, math.nan) * col.scale
    if math.isfinite(v):
        text = col.fmt.format(v)
        return text if set(text) & set("123456789") else text.lstrip("+-")  # no "-0.000"
    if col.key.startswith("settling_time_s") and r.status == "ok":
        return NOT_SETTLED
    return NOT_MEASURED


def _status(r: RunRecord) -> str:
    return f"{r.status}: {r.message}" if r.message and r.status == "error" else r.status


def metric_tables(
    records: Sequence[RunRecord],
    steps: Mapping[str, float],
    columns: Sequence[Column] = METRIC_COLUMNS,
) -> list[Table]:
    """One table per study (spec order): case label, status, the metric columns.

    ``steps`` maps run id -> step size [N] (for the steady-state error in % of the step).
    """
    out = []
    for study in dict.fromkeys(r.study for r in records):
        recs = [r for r in records if r.study == study]
        rows = tuple(
            (
                _short_label(r),
                _status(r),
                *[_value(r, c, steps.get(r.run_id, math.nan)) for c in columns],
            )
            for r in recs
        )
        out.append(
            Table(
                study,
                ("case", "status", *[c.header for c in columns]),
                rows,
                tuple(status_class(r.status) for r in recs),
            )
        )
    return out


def _short_label(r: RunRecord) -> str:
    prefix = f"{r.study}: "
    return r.label[len(prefix) :] if r.label.startswith(prefix) else r.label


def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub Markdown table ('|' escaped)."""
    lines = ["| " + " | ".join(map(_md_cell, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in rows]
    return "\n".join(lines)


def metrics_markdown(tables: Sequence[Table], source: str) -> str:
    """``metrics.md``: a heading and a table per study."""
    parts = [
        f"# Metrics of {source}",
        "",
        "Application of the step, then its removal (down). e_ss: mean force error over "
        "the steady-state window, sign kept, in % of the step; '-': not measured "
        "(unstable or error run); 'not settled': outside the 2 % band at the end of the "
        "window.",
        "",
    ]
    for t in tables:
        parts += [f"## {t.title}", "", markdown_table(t.header, t.rows), ""]
    return "\n".join(parts)


CLAIM_HEADER = ("id", "fig", "claim", "measured as", "numbers", "verdict")


def _onset_text(o: Onset) -> str:
    return (
        f"k_onset = {o.k_onset:.4g} 1/s (k_onset / {NOMINAL_KO:g} = {o.k_onset / NOMINAL_KO:.3f}; "
        f"bracket {o.k_lo:.4g}-{o.k_hi:.4g} 1/s, {o.n_runs} runs, criterion: {o.criterion})"
    )


def onset_note(r: ClaimResult) -> str:
    """What the row of C7 or C8 prints beside its numbers about the onset gain ('' else).

    C7 and C8 get the set's onset gain when the claims were evaluated with one; C8 always
    states the equivalence it rests on (tests/test_equivalence.py). A result, not a verdict.
    """
    parts = []
    if r.id == "C8":
        k = NOMINAL_KO / C8_FACTOR
        parts.append(
            f"beta_e x {C8_FACTOR:g} in the controller is exactly k_o = {k:g} 1/s with "
            f"feed-forward 1/{C8_FACTOR:g} (tests/test_equivalence.py), so C8's overshoot "
            f"means k_onset < {k:g} 1/s"
        )
    if r.id in ("C7", "C8") and r.onset is not None:
        parts.append(_onset_text(r.onset))
    return "; ".join(parts)


def claim_rows(results: Sequence[ClaimResult]) -> tuple[tuple[str, ...], ...]:
    """One row per claim: id, figure, claim, how it is measured, the numbers (with the
    onset note of C7 and C8, `onset_note`), the verdict."""
    rows = []
    for r in results:
        note = onset_note(r)
        numbers = (
            f"{r.detail}. Onset (a result, not part of the verdict): {note}" if note else r.detail
        )
        rows.append((r.id, r.figure, r.claim, r.measured, numbers, r.verdict))
    return tuple(rows)


def claims_markdown(
    sets: Mapping[str, Sequence[ClaimResult]], source: str, claims_map: str = ""
) -> str:
    """``claims.md``: the claims map (``claims_map``, markdown of
    :func:`ehbench.report.matrix.map_markdown`) if any, then per claim set, the count and
    the table."""
    parts = [
        f"# The paper's claims on {source}",
        "",
        "Claims, measures and thresholds as in docs/claims.md (version 2 of the restated "
        "claims); each sub-test prints its own numbers and [ok] or [FAILS]; 'undecided' "
        "names the missing data.",
        "",
    ]
    if not sets:
        parts.append("No claim groups (comparison, ko, beta_e, cv, cl, ports) in the file.")
    if claims_map:
        parts += [claims_map, ""]
    if has_variants(sets):
        parts += [
            f"## {CALIBRATION_TITLE}",
            "",
            CALIBRATION_NOTE,
            "",
            markdown_table(
                calibration_header(sets), (*calibration_rows(sets), calibration_totals(sets))
            ),
            "",
        ]
    for suffix, results in sets.items():
        c = counts(results)
        parts += [
            f"## {set_title(suffix)}: {c['holds']} of {len(results)} hold, "
            f"{c['does not hold']} do not hold, {c['undecided']} undecided",
            "",
            markdown_table(CLAIM_HEADER, claim_rows(results)),
            "",
        ]
    return "\n".join(parts)


def set_title(suffix: str) -> str:
    """Human name of a claim set."""
    if is_variant(suffix):
        return f"Claims on the rig variant {set_label(suffix)} (groups named *{suffix})"
    return "Claims on the groups" if not suffix else f"Claims on the groups named *{suffix}"


# --- the calibration matrix: claim sets x claims ---

CALIBRATION_TITLE = "Calibration: the claims across the rig variants"
CALIBRATION_NOTE = (
    "One row per claim set (a rig variant is the suffix @<variant> of its group names), "
    "one column per claim; the details of each set follow."
)
VERDICT_WORD = {True: "holds", False: "fails", None: "undecided"}


def has_variants(sets: Mapping[str, Sequence[ClaimResult]]) -> bool:
    """Whether any claim set is a rig variant (its suffix has '@')."""
    return any(is_variant(s) for s in sets)


def set_label(suffix: str) -> str:
    """Short name of a claim set for the matrix: the suffix, '(no suffix)' for ''."""
    return suffix or "(no suffix)"


def calibration_header(sets: Mapping[str, Sequence[ClaimResult]]) -> tuple[str, ...]:
    """'claim set', the claim ids (of the first set; every set has the same), 'holds'."""
    first = next(iter(sets.values()), ())
    return ("claim set", *[r.id for r in first], "holds")


def calibration_rows(sets: Mapping[str, Sequence[ClaimResult]]) -> tuple[tuple[str, ...], ...]:
    """One row per claim set: its label, holds / fails / undecided per claim, the count."""
    return tuple(
        (
            set_label(suffix),
            *[VERDICT_WORD[r.holds] for r in results],
            f"{counts(results)['holds']} of {len(results)}",
        )
        for suffix, results in sets.items()
    )


def calibration_totals(sets: Mapping[str, Sequence[ClaimResult]]) -> tuple[str, ...]:
    """The matrix's last row: per claim, in how many of the sets it holds."""
    per_claim = list(zip(*sets.values(), strict=True))
    return (
        "sets where it holds",
        *[f"{sum(r.holds is True for r in col)} of {len(col)}" for col in per_claim],
        "",
    )
