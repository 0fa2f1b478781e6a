"""The plan of a report: which figures a results file gets, in page order, and notes on the
ones it cannot (a missing group, a sampled study too large to draw as transients)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ehbench.analysis import claims as cl
from ehbench.analysis.claims.noisy import parse_noisy
from ehbench.report.cases import Reader, set_heading, set_name, varied_key
from ehbench.report.drawing import (
    SENSITIVITY_GROUPS,
    Drawn,
    FigureSpec,
    asymmetry,
    sensitivity,
    transient,
)
from ehbench.store import RunRecord

MAX_GROUP_RUNS = 50  #: a generic group figure draws at most this many runs (sampled studies)
FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        "fig4",
        "comparison",
        "Fig 4 - NLC, PID and LSFI on the same reference",
        ("force", "error", "travel", "current"),
        None,
        "Force against the reference (inset: the plateau), tracking error F_d - F, piston "
        "travel and valve current of the nominal NLC (k_o = 750 1/s), the PID and the LSFI "
        "controller.",
    ),
    FigureSpec(
        "fig5",
        "ko",
        "Fig 5 - tuning the nominal NLC with k_o",
        ("force", "error", "current"),
        cl.KO_KEY,
        "Force (inset: the plateau), tracking error and current of the NLC over its "
        "error-dynamics gain k_o.",
    ),
    FigureSpec(
        "fig6",
        "beta_e",
        "Fig 6 - robustness to the controller's bulk modulus beta_e",
        ("force", "error", "current"),
        cl.BETA_KEY,
        "The controller's beta_e as a fraction of nominal (850 MPa); rig unchanged.",
    ),
    FigureSpec(
        "fig7",
        "cv",
        "Fig 7 - robustness to the controller's valve coefficient Cv",
        ("force", "error", "current"),
        cl.CV_KEY,
        "The controller's Cv as a fraction of nominal (2.75 cm^3/(s mA MPa^0.5)).",
    ),
    FigureSpec(
        "fig8",
        "cl",
        "Fig 8 - robustness to the controller's leakage coefficient C_L",
        ("force", "error", "current"),
        cl.CL_KEY,
        "The controller's C_L in absolute values (nominal 0.5 cm^3/(s MPa)), including "
        "a negative one; the current barely changes (the paper omits it).",
    ),
)


@dataclass(frozen=True)
class Item:
    """One thing to draw: the progress text and how to draw it."""

    what: str
    draw: Callable[[], Drawn | None]
    claim_set: str = ""  #: the claim set suffix the figure belongs to ('' for the plain set)
    parent: str = ""  #: the stem of the figure this one is a sub-entry of in the navigation
    nav: str = ""  #: its text as a sub-entry (e.g. 'second reference: F1 = 5 kN, T = 0.03 s')


def _by_group(records: Sequence[RunRecord]) -> dict[str, list[RunRecord]]:
    out: dict[str, list[RunRecord]] = {}
    for r in records:
        out.setdefault(r.study, []).append(r)
    return out


def _heading(reader: Reader, suffix: str, rec: RunRecord | None) -> str:
    """`set_heading` of a claim set from its run ``rec``'s stored case, read only for a set
    that has a name ('' for the others)."""
    if not set_name(suffix) or rec is None:
        return ""
    return set_heading(suffix, reader.case(rec.run_id))


def _tag(suffix: str, heading: str) -> str:
    """What a title gets for its claim set: ' (heading)', ' (suffix)' without one, ''."""
    return f" ({heading or suffix[1:]})" if suffix else ""


def _paper_figures(reader: Reader, groups: Mapping[str, list[RunRecord]], suffix: str,
                   nom_id: str, out_dir: Path) -> tuple[list[Item], list[str]]:  # fmt: skip
    """Figs 4-8 of one claim set, and notes on the groups it lacks. A figure of another set
    than '' is titled with the set's heading (`set_heading`, from the group's stored case)
    and is the sub-entry of the same figure of the plain set."""
    items, notes = [], []
    for spec in FIGURES:
        recs = groups.get(spec.group + suffix)
        if not recs:
            notes.append(f"{spec.title.split(' - ')[0]}: no group '{spec.group}{suffix}'")
            continue
        heading = _heading(reader, suffix, recs[0])
        s = FigureSpec(
            f"{spec.stem}_{spec.group}{suffix}",
            spec.group + suffix,
            spec.title + _tag(suffix, heading),
            spec.panels,
            spec.key,
            spec.caption,
        )
        items.append(
            Item(
                f"{s.title} ({len(recs)} runs)",
                lambda r=recs, s=s, n=nom_id: transient(reader, r, s, n, out_dir),
                suffix,
                f"{spec.stem}_{spec.group}" if suffix else "",
                heading or suffix,
            )
        )
    return items, notes


def _set_pages(reader: Reader, ev: cl.Evidence, suffix: str, out_dir: Path) -> list[Item]:
    """The sensitivity page and the valve-port asymmetry of one claim set, if it has them."""
    heading = _heading(reader, suffix, next((g[0] for g in ev.groups.values() if g), None))
    parent = (lambda stem: stem) if suffix else (lambda _stem: "")
    items = []
    if any(g in ev.groups for g, _, _ in SENSITIVITY_GROUPS):
        items.append(
            Item(
                f"sensitivity page{_tag(suffix, heading)}",
                lambda ev=ev, x=suffix, h=heading: sensitivity(ev, out_dir, f"sensitivity{x}", h),
                suffix,
                parent("sensitivity"),
                heading or suffix,
            )
        )
    if "ports" in ev.groups or "ports_equal" in ev.groups:
        items.append(
            Item(
                f"valve-port asymmetry{_tag(suffix, heading)}",
                lambda ev=ev, x=suffix, h=heading: asymmetry(reader, ev, out_dir, f"ports{x}", h),
                suffix,
                parent("ports"),
                heading or suffix,
            )
        )
    return items


def _generic_figures(reader: Reader, groups: Mapping[str, list[RunRecord]],
                     out_dir: Path) -> tuple[list[Item], list[str]]:  # fmt: skip
    """A force and current figure for each group the paper's figures do not draw."""
    items, notes = [], []
    special = {*[f.group for f in FIGURES], "ports", "ports_equal"}
    for name, recs in groups.items():
        parsed = cl.parse_set(name)
        if parsed is not None and parsed[0] in special:
            continue
        if parse_noisy(name) is not None:  # ehbench.report.noisy draws the claim sets' noise
            continue
        if (
            len(recs) > MAX_GROUP_RUNS
        ):  # a sampled study: its analysis figure (ehbench.analysis.gsa)
            notes.append(f"group {name}: {len(recs)} runs, too many to draw as transients")
            continue
        suffix = _generic_suffix(name, groups)
        heading = _heading(reader, suffix, recs[0])
        s = FigureSpec(
            f"group_{name}",
            name,
            f"Group {name}{_tag(suffix, heading)}",
            ("force", "error", "current"),
            varied_key(recs),
            f"Force, tracking error and current of the runs of group '{name}'.",
        )
        items.append(
            Item(
                f"group {name} ({len(recs)} runs)",
                lambda r=recs, s=s: transient(reader, r, s, "", out_dir),
                parsed[1] if parsed is not None else "",
                f"group_{name[: -len(suffix)]}" if suffix else "",
                heading or suffix,
            )
        )
    return items, notes


def _generic_suffix(name: str, groups: Mapping[str, list[RunRecord]]) -> str:
    """'_alt' for a group ``<base>_alt`` whose ``<base>`` is a group too, else ''."""
    suffix = "_alt"
    base = name[: -len(suffix)]
    return suffix if name.endswith(suffix) and base and base in groups else ""


def plan(
    reader: Reader, records: Sequence[RunRecord], sets: Mapping[str, cl.Evidence], out_dir: Path
) -> tuple[list[Item], list[str]]:
    """The figures to draw (in page order) and notes on the ones that cannot be."""
    groups = _by_group(records)
    items, notes = [], []
    for suffix, ev in sets.items():
        nom = cl.nominal_or_none(ev)
        more, why = _paper_figures(
            reader, groups, suffix, nom.run_id if nom is not None else "", out_dir
        )
        items += more + _set_pages(reader, ev, suffix, out_dir)
        notes += why
    more, why = _generic_figures(reader, groups, out_dir)
    return items + more, notes + why
