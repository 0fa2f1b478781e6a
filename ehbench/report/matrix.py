"""The claims map (docs/claims-map.md): claims (rows) x parameter values (columns), per axis.

Pure: the stored spec text and the judged claim sets in, :class:`MapMatrix` out. The axes
are inferred from the ``set:`` keys of the rig-variant groups ``<group>@<variant>`` in the
spec (never from the names): a variant's keys are those its claim groups all set to the
same value; the variant with no keys is the preset (the nominal column). An *axis* is a set
of keys that some variants move (V_b and V_t together are one axis); a variant whose keys
are the disjoint union of two or more axes' keys is a point of a *grid* of those axes.
The nominal column's value is read from the nominal set's stored case (``preset``).

Each matrix has a row per claim (holds / fails / undecided, from the stored verdicts as the
claims module judges them), a row with the count of claims that hold, and a row with the
onset gain k_onset of the column's claim set (``ehbench onset``, attached to C7). A column
whose claim set is not in the file (a grid point not run) shows "-".
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from ehbench.analysis.claims import ClaimResult, parse_set
from ehbench.core.units import registry

VERDICT_WORD = {True: "holds", False: "fails", None: "undecided"}
NOMINAL_TAG = " (preset)"
MAP_TITLE = "Claims map: the claims over the plausible rigs"
MAP_NOTE = (
    "One matrix per parameter of the rig's truth moved alone (axis), and one per grid: a row "
    "per claim, a column per value (the preset's column is the nominal claim set); "
    "k_onset is the onset gain of the column's NLC (docs/onset.md). docs/claims-map.md."
)


@dataclass(frozen=True)
class Column:
    """One column: its label, the values of the matrix's keys, its claim-set suffix
    (None: no such set in the file)."""

    label: str
    suffix: str | None
    values: tuple[Any, ...] = ()


@dataclass(frozen=True)
class MapMatrix:
    """A claims-by-parameter matrix: the axis (or grid) title, its keys and columns."""

    title: str
    keys: tuple[str, ...]
    columns: tuple[Column, ...]
    grid: tuple[tuple[str, ...], ...] = ()  #: the key groups of a grid's axes ((): an axis)

    def header(self) -> tuple[str, ...]:
        return ("claim", *[c.label for c in self.columns])

    def cells(
        self, sets: Mapping[str, Sequence[ClaimResult]]
    ) -> list[tuple[str, list[ClaimResult | None]]]:
        """(claim id, the result in each column or None) per claim, in the claims' order."""
        ids = _claim_ids(sets)
        by = {c.suffix: {r.id: r for r in sets.get(c.suffix, ())} for c in self.columns if c.suffix}
        return [(i, [by.get(c.suffix, {}).get(i) if c.suffix else None for c in self.columns])
                for i in ids]  # fmt: skip

    def rows(self, sets: Mapping[str, Sequence[ClaimResult]]) -> list[tuple[str, ...]]:
        """The rows as text: one per claim, then 'claims that hold' and 'k_onset [1/s]'."""
        out = [(i, *[VERDICT_WORD[r.holds] if r else "-" for r in rs])
               for i, rs in self.cells(sets)]  # fmt: skip
        out.append(("claims that hold", *[_count(sets, c) for c in self.columns]))
        out.append(("k_onset [1/s]", *[onset_text(sets, c.suffix) for c in self.columns]))
        return out


def _claim_ids(sets: Mapping[str, Sequence[ClaimResult]]) -> list[str]:
    first = next(iter(sets.values()), ())
    return [r.id for r in first]


def _count(sets: Mapping[str, Sequence[ClaimResult]], c: Column) -> str:
    if not c.suffix or c.suffix not in sets:
        return "-"
    rs = sets[c.suffix]
    return f"{sum(r.holds is True for r in rs)} of {len(rs)}"


def onset_text(sets: Mapping[str, Sequence[ClaimResult]], suffix: str | None) -> str:
    """The stored onset gain of a claim set as the matrix shows it ('-': none stored)."""
    o = next((r.onset for r in sets.get(suffix or "", ()) if r.onset is not None), None)
    if not suffix or o is None:
        return "-"
    if math.isinf(o.k_onset):
        return f"> {o.k_lo:g}"
    if o.k_lo == 0.0:
        return f"<= {o.k_hi:g}"
    return f"{o.k_onset:.0f}"


# --- inference of the axes from the spec ---


def variant_keys(spec_text: str) -> dict[str, dict[str, Any]]:
    """Claim-set suffix ('@<variant>') -> the keys its claim groups all set alike (as
    written), in spec order; {} for a spec without variant groups."""
    doc = yaml.safe_load(spec_text) or {}
    groups = doc.get("groups") or {}
    per: dict[str, list[dict[str, Any]]] = {}
    for name, body in groups.items():
        parsed = parse_set(str(name))
        if parsed is None or "@" not in parsed[1]:
            continue
        per.setdefault(parsed[1], []).append(dict((body or {}).get("set") or {}))
    out = {}
    for suffix, sets in per.items():
        common = dict(sets[0])
        for s in sets[1:]:
            common = {k: v for k, v in common.items() if k in s and s[k] == v}
        out[suffix] = common
    return out


def magnitude(value: Any) -> float:
    """A value as written in a spec, in SI base units (booleans 0/1; NaN if unreadable)."""
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        return float(value)
    try:
        q = registry().Quantity(str(value))
        return float(q.to_base_units().magnitude) if hasattr(q, "to_base_units") else float(q)
    except Exception:  # pint raises several unrelated types for bad strings
        return math.nan


def _unit_of(values: Sequence[Any]) -> str:
    """The unit the values are written in ('' for plain numbers)."""
    for v in values:
        if isinstance(v, str) and " " in v.strip():
            return v.strip().split(" ", 1)[1]
    return ""


def _label(value: Any) -> str:
    return (
        value
        if isinstance(value, str)
        else f"{value:g}"
        if isinstance(value, float)
        else str(value)
    )


def _preset_label(si: float, unit: str) -> str:
    """The preset's value (SI) in the axis's unit, tagged."""
    if math.isnan(si):
        return "preset"
    text = f"{si / magnitude('1 ' + unit):.4g} {unit}" if unit else f"{si:.4g}"
    return text + NOMINAL_TAG


def _axis_title(keys: Sequence[str]) -> str:
    return " = ".join(keys)


def _short(keys: Sequence[str]) -> str:
    return " = ".join(k.rsplit(".", 1)[-1] for k in keys)


def _partition(target: frozenset[str], parts: Sequence[frozenset[str]]) -> list[frozenset[str]]:
    """Axes (disjoint, from ``parts``, each smaller than ``target``) whose union is ``target``
    ([] if none)."""
    cands = [p for p in parts if p < target]
    for n in range(2, len(cands) + 1):
        for combo in itertools.combinations(cands, n):
            if sum(len(c) for c in combo) == len(target) and frozenset().union(*combo) == target:
                return list(combo)
    return []


def claims_map(
    spec_text: str,
    sets: Mapping[str, Sequence[ClaimResult]],
    preset: Callable[[str], Any] | None = None,
) -> list[MapMatrix]:
    """The matrices of a claims map: one per axis (spec order), then one per grid.

    Parameters
    ----------
    spec_text : str
        The stored spec (``provenance()['spec_text']``).
    sets : mapping
        Claim-set suffix -> judged claims (``ehbench.report.build.judge``).
    preset : callable, optional
        Dotted key -> the preset's value (SI) from the nominal set's stored case.

    Returns [] when the spec has no variant groups or no axis.
    """
    keys = {s: k for s, k in variant_keys(spec_text).items() if s in sets}
    nominal = next((s for s, k in keys.items() if not k), None)
    order: list[frozenset[str]] = []
    for k in keys.values():
        ks = frozenset(k)
        if ks and ks not in order:
            order.append(ks)
    grids = {ks: p for ks in order if (p := _partition(ks, order))}
    axes = [ks for ks in order if ks not in grids]
    out = []
    ordered_keys: dict[frozenset[str], tuple[str, ...]] = {}
    for ax in axes:
        members = [(s, k) for s, k in keys.items() if frozenset(k) == ax]
        names = tuple(members[0][1])  # in the order the spec writes them
        ordered_keys[ax] = names
        out.append(_axis_matrix(names, members, nominal, preset))
    for parts in grids.values():
        parts = sorted(parts, key=axes.index)
        out.append(_grid_matrix([ordered_keys[p] for p in parts], keys, nominal, preset))
    return out


def _preset_raw(names: Sequence[str], preset: Callable[[str], Any] | None) -> Any:
    """The preset's value of the first key as stored (None if unknown)."""
    try:
        return None if preset is None else preset(names[0])
    except (KeyError, TypeError, ValueError):
        return None


def _nominal_si(names: Sequence[str], preset: Callable[[str], Any] | None) -> float:
    if preset is None:
        return math.nan
    try:
        return magnitude(preset(names[0]))
    except (KeyError, TypeError, ValueError):
        return math.nan


def _axis_matrix(
    names: tuple[str, ...],
    members: Sequence[tuple[str, Mapping[str, Any]]],
    nominal: str | None,
    preset: Callable[[str], Any] | None,
) -> MapMatrix:
    unit = _unit_of([k[names[0]] for _, k in members])
    cols = [(magnitude(k[names[0]]), Column(_label(k[names[0]]), s, (k[names[0]],)))
            for s, k in members]  # fmt: skip
    if nominal is not None:
        si = _nominal_si(names, preset)
        switch = all(isinstance(k[names[0]], bool) for _, k in members) and not math.isnan(si)
        label = f"{bool(si)}{NOMINAL_TAG}" if switch else _preset_label(si, unit)
        raw = _preset_raw(names, preset)
        if math.isnan(si) and isinstance(raw, str):  # a categorical axis (a model name)
            label = f"{raw}{NOMINAL_TAG}"
        cols.append((si, Column(label, nominal, (si,))))
    if all(not math.isnan(v) for v, _ in cols):
        cols.sort(key=lambda vc: vc[0])
    return MapMatrix(f"{_short(names)} ({_axis_title(names)})", names, tuple(c for _, c in cols))


def _grid_matrix(
    axes: Sequence[tuple[str, ...]],
    keys: Mapping[str, Mapping[str, Any]],
    nominal: str | None,
    preset: Callable[[str], Any] | None,
) -> MapMatrix:
    """Every combination of the grid's values on each axis (the preset's included), each
    column the claim set that has exactly those values, '-' if none."""
    firsts = [k for a in axes for k in a]
    allkeys = {k for a in axes for k in a}
    coords: list[list[tuple[float, Any]]] = []
    units = []
    for a in axes:
        seen = {}
        for k in keys.values():
            if set(k) == allkeys and a[0] in k:
                seen.setdefault(k[a[0]], magnitude(k[a[0]]))
        units.append(_unit_of(list(seen)))
        coords.append(sorted(((si, v) for v, si in seen.items()), key=lambda t: t[0]))
        coords[-1].append((_nominal_si(a, preset), None))  # None: the preset's value
        coords[-1].sort(key=lambda t: math.inf if math.isnan(t[0]) else t[0])
    cols = []
    for combo in itertools.product(*coords):
        moved = {a[0]: v for a, (_, v) in zip(axes, combo, strict=True) if v is not None}
        want = {k: moved[a[0]] for a in axes if a[0] in moved for k in a}
        suffix = next((s for s, k in keys.items() if dict(k) == want), None)
        if not want:
            suffix = nominal
        label = " / ".join(
            _label(v) if v is not None else _preset_label(si, units[n])
            for n, (si, v) in enumerate(combo)
        )
        cols.append(Column(label, suffix, tuple(v for _, v in combo)))
    title = "grid " + " x ".join(_short(a) for a in axes) + " (columns: "
    title += " / ".join(_short(a) for a in axes) + ")"
    return MapMatrix(title, tuple(firsts), tuple(cols), tuple(axes))


def grid_summary(
    m: MapMatrix, sets: Mapping[str, Sequence[ClaimResult]]
) -> tuple[tuple[str, ...], list[tuple[str, ...]]] | None:
    """A two-axis grid as a table of its own: first axis down, second across, each cell
    'n of N hold, k_onset'; None for an axis or a grid of other than two axes."""
    if len(m.grid) != 2:
        return None
    firsts = {c.values[0] for c in m.columns}
    n_across = len(m.columns) // len(firsts)
    labels = [c.label.split(" / ") for c in m.columns]
    header = (f"{_short(m.grid[0])} (down) / {_short(m.grid[1])} (across)",
              *[labels[j][1] for j in range(n_across)])  # fmt: skip
    rows = []
    for i in range(0, len(m.columns), n_across):
        cells = [f"{_count(sets, c)} hold, k_onset {onset_text(sets, c.suffix)}"
                 for c in m.columns[i : i + n_across]]  # fmt: skip
        rows.append((labels[i][0], *cells))
    return header, rows


def lookup(case: Mapping[str, Any] | None) -> Callable[[str], Any]:
    """A dotted key -> value reader of a stored case dict (``rig.specimen.K_s``)."""

    def get(key: str) -> Any:
        node: Any = case
        for part in key.split("."):
            node = node[part]
        return node

    return get


def map_markdown(maps: Sequence[MapMatrix], sets: Mapping[str, Sequence[ClaimResult]]) -> str:
    """The claims map as markdown: the title, the note, each matrix (a grid of two axes also
    as its summary table); '' without matrices."""
    from ehbench.report.tables import markdown_table

    if not maps:
        return ""
    parts = [f"## {MAP_TITLE}", "", MAP_NOTE, ""]
    for m in maps:
        parts += [f"### {m.title}", "", markdown_table(m.header(), m.rows(sets)), ""]
        summary = grid_summary(m, sets)
        if summary is not None:
            parts += [markdown_table(*summary), ""]
    return "\n".join(parts)


VERDICT_CLASS = {"holds": "holds", "fails": "fails", "undecided": "undecided"}


def map_html(maps: Sequence[MapMatrix], sets: Mapping[str, Sequence[ClaimResult]]) -> str:
    """The claims map as HTML: coloured cells (the claim's detail as tooltip, linked to the
    column's claim table); '' without matrices."""
    import html

    def esc(v: Any) -> str:
        return html.escape(str(v), quote=True)

    if not maps:
        return ""
    parts = [f'<h3 id="claims-map">{esc(MAP_TITLE)}</h3><p class="muted">{esc(MAP_NOTE)} '
             "Hover a cell for its numbers; click it for the claim set's table.</p>"]  # fmt: skip
    for m in maps:
        head = "".join(f"<th>{esc(h)}</th>" for h in m.header())
        rows = []
        for cid, results in m.cells(sets):
            cells = "".join(
                f'<td class="{VERDICT_CLASS[VERDICT_WORD[r.holds]]}" title="{esc(r.detail)}">'
                f'<a href="#{esc(cid + (c.suffix or ""))}">{VERDICT_WORD[r.holds]}</a></td>'
                if r is not None
                else "<td>-</td>"
                for c, r in zip(m.columns, results, strict=True)
            )
            rows.append(f"<tr><td>{esc(cid)}</td>{cells}</tr>")
        for row in m.rows(sets)[-2:]:
            rows.append("<tr>" + "".join(f"<td>{esc(x)}</td>" for x in row) + "</tr>")
        parts.append(f"<h4>{esc(m.title)}</h4>")
        parts.append(f'<div class="scroll"><table class="matrix"><tr>{head}</tr>'
                     f'{"".join(rows)}</table></div>')  # fmt: skip
        summary = grid_summary(m, sets)
        if summary is not None:
            h, rs = summary
            body = "".join("<tr>" + "".join(f"<td>{esc(x)}</td>" for x in r) + "</tr>" for r in rs)
            heads = "".join(f"<th>{esc(x)}</th>" for x in h)
            parts.append(
                f'<div class="scroll"><table class="matrix"><tr>{heads}</tr>{body}</table></div>'
            )
    return "\n".join(parts)
