"""The nightly metrics history: one JSON line per nightly run, and its trend figure.

Each line (``docs/regression.md``) records when and from which commit the nightly ran, the
regression verdict against the baseline, the run counts by status, the headline metrics of
the nominal run (the spec's base case, found by its run id) and how many of the paper's
claims hold (:mod:`ehbench.analysis.claims`, with the step sizes of
:meth:`~ehbench.analysis.claims.CaseInfo.from_case`, as in the report). Reading is strict:
a line that is not a JSON object is an error naming the line.

:func:`history_figure` is what the report calls: the trend of the headline metrics, or None
when there is no history yet. The figure is a bare ``matplotlib.figure.Figure`` (no pyplot
state).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

from ehbench import store
from ehbench.analysis import claims
from ehbench.analysis.baseline import Run
from ehbench.analysis.comparison import Comparison
from ehbench.core.clock import now_iso, parse_iso
from ehbench.core.codec import decode_float, encode_float
from ehbench.core.errors import EhbenchError
from ehbench.sim.metrics import HEADLINE
from ehbench.store import status_class

DOWN = "_down"  #: suffix of the removal-step metrics, drawn dashed next to the application


class HistoryError(EhbenchError, ValueError):
    """A history file that cannot be read (the message names the line)."""


# --- the line ---------------------------------------------------------------------------


def nominal_run_id(prov: Mapping[str, Any]) -> str | None:
    """Run id of the base case of the spec stored in the results' provenance, or None.

    Rebuilds the case from ``spec_text`` and ``spec_overrides`` (no simulation)."""
    from ehbench.core.strict import SpecError
    from ehbench.study.spec import apply_override, build_case, parse_override, read_yaml

    try:
        doc = read_yaml(str(prov.get("spec_text", "")), "spec_text")
        for item in prov.get("spec_overrides") or []:
            apply_override(doc, *parse_override(item))
        return build_case(doc, label="base").run_id()
    except (SpecError, ValueError, TypeError):
        return None


def _nominal(runs: Sequence[Run], run_id: str | None) -> dict[str, Any] | None:
    run = next((r for r in runs if r.run_id == run_id), None)
    if run is None:
        return None
    keys = [k + s for k in HEADLINE for s in ("", DOWN) if k + s in run.metrics]
    return {"run_id": run.run_id, "label": run.label, "status": run.status,
            "metrics": {k: encode_float(run.metrics[k]) for k in keys}}  # fmt: skip


def history_entry(runs: Sequence[Run], prov: Mapping[str, Any], comparison: Comparison | None,
                  claims: Mapping[str, int] | None, date: str, results: str = "",
                  baseline: str = "") -> dict[str, Any]:  # fmt: skip
    """One history line (pure): date, commit, regression verdict, counts, headline, claims."""
    counts = {"ok": 0, "unstable": 0, "error": 0}
    for r in runs:
        counts[status_class(r.status)] += 1
    regression = None
    if comparison is not None:
        regression = {"passed": comparison.passed, **comparison.counts()}
    return {"date": date, "git_commit": prov.get("git_commit", ""),
            "git_dirty": bool(prov.get("git_dirty", False)),
            "spec_name": prov.get("spec_name", ""), "spec_sha256": prov.get("spec_sha256", ""),
            "results": results, "baseline": baseline, "regression": regression,
            "runs": counts, "nominal": _nominal(runs, nominal_run_id(prov)),
            "claims": dict(claims) if claims is not None else None}  # fmt: skip


# --- claims ----------------------------------------------------------------------------


def claims_counts(results: Path) -> dict[str, int] | None:
    """{"holds", "does not hold", "undecided"} of the paper's claims on the plain claim set
    of the results, or None if the file has no claim groups."""
    records = store.read_table(results)
    cases = {r.run_id: claims.CaseInfo.from_case(store.read_case(results, r.run_id))
             for r in records}  # fmt: skip
    sets = claims.split_sets(records, cases)
    if "" not in sets:
        return None
    return dict(claims.counts(claims.evaluate_claims(sets[""])))


# --- the file ---------------------------------------------------------------------------


def append_history(path: Path, entry: Mapping[str, Any]) -> None:
    """Append one line (strict JSON, NaN as "NaN") to the history file, creating it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fh.write(json.dumps(entry, allow_nan=False, separators=(",", ":")) + "\n")


def read_history(path: Path) -> list[dict[str, Any]]:
    """Every line of the history file ([] if it does not exist); HistoryError on a bad line."""
    if not path.is_file():
        return []
    out = []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except json.JSONDecodeError as exc:
            raise HistoryError(f"{path}:{n}: not a JSON line ({exc.msg})") from None
        if not isinstance(entry, dict) or "date" not in entry:
            raise HistoryError(f"{path}:{n}: expected an object with a date")
        out.append(entry)
    return out


# --- the trend figure -------------------------------------------------------------------


def _date(entry: Mapping[str, Any]) -> datetime:
    return parse_iso(entry["date"])


def _series(entries: Sequence[Mapping[str, Any]], key: str) -> list[float]:
    out = []
    for e in entries:
        m = (e.get("nominal") or {}).get("metrics", {})
        out.append(decode_float(m[key]) if key in m else math.nan)
    return out


def trend_figure(entries: Sequence[Mapping[str, Any]]) -> Any:
    """The history as a figure: one panel per headline metric of the nominal run
    (application solid, removal dashed), then the regression failures and the claims.
    Nights whose regression failed are marked with a red cross on every panel."""
    from matplotlib.figure import Figure

    dates = [_date(e) for e in entries]
    failed = [e.get("regression") is not None and not e["regression"]["passed"] for e in entries]
    n = len(HEADLINE) + 1  # the headline panels, then the status panel
    fig = Figure(figsize=(10, 2.5 * ((n + 1) // 2)), layout="constrained")
    axes = list(fig.subplots((n + 1) // 2, 2, sharex=True).ravel())
    for ax in axes[n:]:  # an odd count leaves one cell empty
        fig.delaxes(ax)
    axes = axes[:n]
    for ax, (key, (title, unit, scale)) in zip(axes, HEADLINE.items(), strict=False):
        for suffix, style, name in (("", "-o", "application"), (DOWN, "--s", "removal")):
            ys = [scale * v for v in _series(entries, key + suffix)]
            ax.plot(dates, ys, style, ms=3, label=name)
            bad = [(d, y) for d, y, f in zip(dates, ys, failed, strict=True) if f]
            if bad:
                ax.plot(*zip(*bad, strict=True), "x", color="red", ms=8, mew=2)
        ax.set_title(f"nominal NLC: {title}")
        ax.set_ylabel(f"{title} [{unit}]")
    if any(failed):
        axes[0].plot([], [], "x", color="red", ms=8, mew=2, label="regression failed")
    axes[0].legend(fontsize="small")
    _status_panel(axes[-1], entries, dates)
    for ax in axes[-2:]:
        ax.set_xlabel("nightly run (UTC date)")
        ax.tick_params(axis="x", labelrotation=30, labelbottom=True)
    fig.suptitle(f"nightly history: {len(entries)} runs, {entries[-1]['date'] if entries else ''}")
    return fig


def _status_panel(ax: Any, entries: Sequence[Mapping[str, Any]], dates: list[datetime]) -> None:
    holds = [(e.get("claims") or {}).get("holds", math.nan) for e in entries]
    total = [sum((e.get("claims") or {}).values()) or math.nan for e in entries]
    fails = [(e.get("regression") or {}).get("failures", math.nan) for e in entries]
    ax.step(dates, holds, "-o", where="mid", color="green", ms=3, label="claims holding")
    ax.step(dates, total, ":", where="mid", color="green", label="claims judged")
    ax.set_ylabel("claims [-]")
    ax.set_ylim(bottom=0)
    right = ax.twinx()
    right.step(dates, fails, "-o", where="mid", color="red", ms=3, label="regressions")
    right.set_ylabel("regressions (failed rows) [-]", color="red")
    right.set_ylim(bottom=0)
    ax.set_title("claims of docs/claims.md, regressions against the baseline")
    lines = ax.get_lines() + right.get_lines()
    ax.legend(lines, [x.get_label() for x in lines], fontsize="small")


def history_figure(history_path: str | Path) -> Any:
    """The trend figure of a history file, or None if it has no lines (for the report)."""
    entries = read_history(Path(history_path))
    return trend_figure(entries) if entries else None


def write_figure(fig: Any, path: Path) -> list[Path]:
    """Save as PNG at ``path`` and SVG next to it; the paths written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    out = [path.with_suffix(".png"), path.with_suffix(".svg")]
    for p in out:
        fig.savefig(p, dpi=120)
    return out


def record(history: Path, trend: Path | None, results: Path, runs: Sequence[Run],
           prov: Mapping[str, Any], comparison: Comparison | None,
           baseline: str = "") -> dict[str, Any]:  # fmt: skip
    """Append tonight's line to ``history`` and, if ``trend`` is given, draw the whole
    history there (PNG and SVG); the line appended."""
    entry = history_entry(runs, prov, comparison, claims_counts(results), now_iso(),
                          str(results), baseline)  # fmt: skip
    append_history(history, entry)
    if trend is not None:
        write_figure(trend_figure(read_history(history)), trend)
    return entry
