"""The self-contained ``index.html`` of a report (pure: a :class:`Page` in, a string out).

Everything is in the one file: the CSS inline, the figures as base64 PNG (the SVG and PNG
files beside it are linked for download). Order: summary, the claims table, figures,
metric tables, notes, provenance (the spec text collapsed).
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ehbench.analysis.claims import ClaimResult, counts, is_variant, parse_set
from ehbench.report.tables import (
    CALIBRATION_NOTE,
    CALIBRATION_TITLE,
    CLAIM_HEADER,
    VERDICT_WORD,
    Table,
    calibration_header,
    calibration_rows,
    calibration_totals,
    claim_rows,
    has_variants,
    set_label,
    set_title,
)

CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:1.5em auto;
max-width:1250px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:1.8em}h3{margin-bottom:.3em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0 1em}
th,td{border:1px solid #ddd;padding:.25em .5em;vertical-align:top}
th{background:#f3f3f3;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
tr.holds td.verdict{background:#d9f2d9;color:#145214;font-weight:600}
tr.fails td.verdict{background:#f8d7d7;color:#7a1010;font-weight:600}
tr.undecided td.verdict{background:#eee;color:#555;font-weight:600}
tr.unstable td,tr.error td{background:#fff4e0}
.summary{font-size:1.05em}.muted{color:#666;font-size:.9em}
figure{margin:1em 0 2em}figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.9em;color:#444}pre{background:#f7f7f7;padding:.8em;overflow-x:auto;
font-size:.85em}details{margin:.5em 0}code{font-size:.9em}
.scroll{overflow-x:auto}ul.toc{columns:2;font-size:.92em}ul.toc ul{margin:0;font-size:.92em}
table.matrix td{text-align:center;white-space:nowrap}table.matrix td:first-child{text-align:left}
td.holds{background:#d9f2d9;color:#145214}td.fails{background:#f8d7d7;color:#7a1010}
td.undecided{background:#eee;color:#555}td.holds a,td.fails a,td.undecided a{color:inherit}
"""

VERDICT_CLASS = {True: "holds", False: "fails", None: "undecided"}


@dataclass(frozen=True)
class FigureItem:
    """A rendered figure: anchor name, title, caption, PNG bytes, files, notes."""

    name: str
    title: str
    caption: str
    png: bytes
    files: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    claim_set: str = ""  #: suffix of the claim set it belongs to (variants are collapsed)
    parent: str = ""  #: name of the figure it is a sub-entry of (e.g. its nominal-reference twin)
    nav: str = ""  #: its text as a sub-entry of the navigation


@dataclass(frozen=True)
class Page:
    """Everything the page shows."""

    title: str
    source: str
    generated: str
    provenance: Mapping[str, Any]
    status_counts: Mapping[str, int]
    claim_sets: Mapping[str, Sequence[ClaimResult]]
    figures: Sequence[FigureItem]
    tables: Sequence[Table]
    notes: Sequence[str] = ()
    elapsed_s: float = float("nan")
    verdict_counts: Mapping[str, int] = field(default_factory=dict)
    set_headings: Mapping[str, str] = field(default_factory=dict)  #: suffix -> its reference
    claims_map: str = ""  #: the claims-map matrices (HTML of ehbench.report.matrix.map_html)
    noise: str = ""  #: HTML of the claims under sensor noise (ehbench.report.noisy)


def esc(value: Any) -> str:
    """HTML-escaped text of any value."""
    return html.escape(str(value), quote=True)


def _table(
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    classes: Sequence[str] = (),
    numeric_from: int = 99,
) -> str:
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = []
    for k, row in enumerate(rows):
        cls = f' class="{esc(classes[k])}"' if k < len(classes) and classes[k] else ""
        cells = "".join(
            f'<td class="num">{esc(c)}</td>' if j >= numeric_from else f"<td>{esc(c)}</td>"
            for j, c in enumerate(row)
        )
        body.append(f"<tr{cls}>{cells}</tr>")
    return f'<div class="scroll"><table><tr>{head}</tr>{"".join(body)}</table></div>'


def _matrix(sets: Mapping[str, Sequence[ClaimResult]]) -> str:
    """The calibration matrix: a row per claim set, a coloured cell per claim (its detail as
    tooltip, linked to the set's table), the count; the totals row last."""
    head = "".join(f"<th>{esc(h)}</th>" for h in calibration_header(sets))
    rows = []
    for (suffix, results), row in zip(sets.items(), calibration_rows(sets), strict=True):
        cells = "".join(
            f'<td class="{VERDICT_CLASS[r.holds]}" title="{esc(r.detail)}">'
            f'<a href="#{esc(r.id + suffix)}">{esc(VERDICT_WORD[r.holds])}</a></td>'
            for r in results
        )
        rows.append(
            f'<tr><td><a href="#set{esc(suffix)}">{esc(row[0])}</a></td>{cells}'
            f"<td>{esc(row[-1])}</td></tr>"
        )
    rows.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in calibration_totals(sets)) + "</tr>")
    return (
        f'<h3>{esc(CALIBRATION_TITLE)}</h3><p class="muted">{esc(CALIBRATION_NOTE)} Hover a '
        f"cell for its numbers; click it for the set's table.</p>"
        f'<div class="scroll"><table class="matrix"><tr>{head}</tr>{"".join(rows)}</table></div>'
    )


def _claims(
    sets: Mapping[str, Sequence[ClaimResult]],
    headings: Mapping[str, str] | None = None,
    claims_map: str = "",
) -> str:
    if not sets:
        return "<p>No claim groups (comparison, ko, beta_e, cv, cl, ports) in the file.</p>"
    parts = [claims_map] if claims_map else []
    parts += [_matrix(sets)] if has_variants(sets) else []
    for suffix, results in sets.items():
        c = counts(results)
        heading = (headings or {}).get(suffix, "")
        title = (
            f"{set_title(suffix)}{f' ({heading})' if heading else ''}: "
            f"{c['holds']} of {len(results)} hold, "
            f"{c['does not hold']} do not hold, {c['undecided']} undecided"
        )
        head = "".join(f"<th>{esc(h)}</th>" for h in CLAIM_HEADER)
        rows = []
        for r, row in zip(results, claim_rows(results), strict=True):
            cells = "".join(f"<td>{esc(c)}</td>" for c in row[:-1])
            rows.append(
                f'<tr class="{VERDICT_CLASS[r.holds]}" id="{esc(r.id + suffix)}">'
                f'{cells}<td class="verdict">{esc(row[-1])}</td></tr>'
            )
        table = f'<div class="scroll"><table><tr>{head}</tr>{"".join(rows)}</table></div>'
        if is_variant(suffix):
            parts.append(
                f'<details id="set{esc(suffix)}"><summary>{esc(title)}</summary>{table}</details>'
            )
        else:
            parts.append(f'<h3 id="set{esc(suffix)}">{esc(title)}</h3>{table}')
    return "\n".join(parts)


def _variant_of_study(name: str) -> str:
    """The variant claim-set suffix of a study name, '' if it is none."""
    parsed = parse_set(name)
    return parsed[1] if parsed is not None and is_variant(parsed[1]) else ""


def _collapsed(items: Sequence[tuple[str, str]], what: str) -> str:
    """(set suffix, html) pairs: '' inline, each variant set in one <details> (first-seen
    order)."""
    inline = [h for s, h in items if not s]
    by_set: dict[str, list[str]] = {}
    for s, h in items:
        if s:
            by_set.setdefault(s, []).append(h)
    return "".join(inline) + "".join(
        f"<details><summary>{esc(what)} of the rig variant {esc(set_label(s))} "
        f"({len(hs)})</summary>{''.join(hs)}</details>"
        for s, hs in by_set.items()
    )


def _figure(f: FigureItem) -> str:
    data = base64.b64encode(f.png).decode("ascii")
    links = " ".join(f'<a href="{esc(p)}">{esc(p)}</a>' for p in f.files)
    notes = "".join(f"<li>{esc(n)}</li>" for n in f.notes)
    return (
        f'<figure id="{esc(f.name)}"><h3>{esc(f.title)}</h3>'
        f'<img alt="{esc(f.title)}" src="data:image/png;base64,{data}">'
        f'<figcaption>{esc(f.caption)} <span class="muted">Files: {links}</span>'
        f"{f'<ul>{notes}</ul>' if notes else ''}</figcaption></figure>"
    )


def _provenance(p: Mapping[str, Any], status_counts: Mapping[str, int]) -> str:
    rows = [
        ("spec", p.get("spec_name", "")),
        ("spec sha256", p.get("spec_sha256", "")),
        ("overrides", json.dumps(p.get("spec_overrides", []))),
        ("ehbench version", p.get("ehbench_version", "")),
        (
            "git commit",
            f"{p.get('git_commit', '')}{' (uncommitted changes)' if p.get('git_dirty') else ''}",
        ),
        ("started / finished", f"{p.get('started', '')} / {p.get('finished', '')}"),
        ("host / platform", f"{p.get('host', '')} / {p.get('platform', '')}"),
        ("python", p.get("python", "")),
        ("runs listed / unique", f"{p.get('n_listed', '')} / {p.get('n_unique', '')}"),
        ("runs by status", _counts(status_counts)),
        ("packages", ", ".join(f"{k} {v}" for k, v in (p.get("packages") or {}).items())),
    ]
    sessions = p.get("sessions") or []
    srows = [
        (
            str(k),
            s.get("started", ""),
            s.get("finished", ""),
            s.get("state", ""),
            str(s.get("git_commit", ""))[:12],
            ", ".join(f"{a} {b}" for a, b in (s.get("counts") or {}).items()),
            " ".join(map(str, s.get("argv", []))),
        )
        for k, s in enumerate(sessions)
    ]
    spec = p.get("spec_text", "")
    return (
        _table(("item", "value"), [(a, str(b)) for a, b in rows])
        + "<h3>Sessions (invocations of ehbench run)</h3>"
        + _table(("#", "started", "finished", "state", "commit", "counts", "command"), srows)
        + f"<details><summary>Spec text ({len(spec.splitlines())} lines)</summary>"
        f"<pre>{esc(spec)}</pre></details>"
    )


def _counts(counts: Mapping[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in counts.items())


def nested(figures: Sequence[FigureItem]) -> list[tuple[FigureItem, list[FigureItem]]]:
    """The figures outside the rig variants, each with its sub-entries (the figures whose
    ``parent`` it is), in page order; a figure whose parent is absent stands on its own."""
    plain = [f for f in figures if not is_variant(f.claim_set)]
    names = {f.name for f in plain}
    subs: dict[str, list[FigureItem]] = {}
    for f in plain:
        if f.parent in names and f.parent != f.name:
            subs.setdefault(f.parent, []).append(f)
    return [(f, subs.get(f.name, [])) for f in plain if f.parent not in names or f.parent == f.name]


def _toc(figures: Sequence[FigureItem]) -> str:
    """The navigation: each figure once, its second-reference twin as a sub-entry."""
    entries = []
    for f, subs in nested(figures):
        sub = "".join(
            f'<li><a href="#{esc(s.name)}">{esc(s.nav or s.title)}</a></li>' for s in subs
        )
        sub = f"<ul>{sub}</ul>" if sub else ""
        entries.append(f'<li><a href="#{esc(f.name)}">{esc(f.title)}</a>{sub}</li>')
    if any(is_variant(f.claim_set) for f in figures):
        entries.append("<li>figures of each rig variant: collapsed below, per variant</li>")
    return f'<ul class="toc">{"".join(entries)}</ul>'


def render(page: Page) -> str:
    """The whole page as one HTML string."""
    sc = page.status_counts
    verdicts = f"; verdicts: {_counts(page.verdict_counts)}" if page.verdict_counts else ""
    summary = (
        f'<p class="summary">Results file <code>{esc(page.source)}</code>: '
        f"{sum(sc.values())} runs ({_counts(sc)}){esc(verdicts)}; "
        f"spec <b>{esc(page.provenance.get('spec_name', ''))}</b>. "
        f'<span class="muted">Report generated {esc(page.generated)}'
        f"{f' in {page.elapsed_s:.1f} s' if page.elapsed_s == page.elapsed_s else ''}; "
        f"read from the results file only, nothing simulated.</span></p>"
    )
    toc = _toc(page.figures)
    ordered = [g for f, subs in nested(page.figures) for g in (f, *subs)]
    ordered += [f for f in page.figures if is_variant(f.claim_set)]
    figures = _collapsed(
        [(f.claim_set if is_variant(f.claim_set) else "", _figure(f)) for f in ordered],
        "Figures",
    )
    tables = _collapsed(
        [
            (
                _variant_of_study(t.title),
                f"<h3>{esc(t.title)}</h3>" + _table(t.header, t.rows, t.status, 2),
            )
            for t in page.tables
        ],
        "Metric tables",
    )
    notes = "".join(f"<li>{esc(n)}</li>" for n in page.notes)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{esc(page.title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>{CSS}</style></head><body>
<h1>{esc(page.title)}</h1>
{summary}
<h2 id="claims">The paper's claims</h2>
<p class="muted">Each claim of docs/claims.md computed from the stored metrics; thresholds as
written there. Step metrics are of the application of the step unless the claim says
removal.</p>
{_claims(page.claim_sets, page.set_headings, page.claims_map)}
{page.noise}
<h2 id="figures">Figures</h2>
{toc}
{figures}
<h2 id="metrics">Metrics</h2>
<p class="muted">Application of the step, then its removal (down); e_ss in % of the step,
sign kept; '-' not measured (unstable or error run).
Full table: <a href="metrics.csv">metrics.csv</a>.</p>
{tables}
{f'<h2 id="notes">Notes</h2><ul>{notes}</ul>' if notes else ""}
<h2 id="provenance">Provenance</h2>
{_provenance(page.provenance, page.status_counts)}
</body></html>
"""
