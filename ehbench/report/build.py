"""``build_report(results, out_dir)``: read the HDF5 file, draw, tabulate, judge, write.

The one place of the report that touches files. It reads the results file through the
reading API of :mod:`ehbench.store` (never simulates: nothing here imports the simulator),
judges the claims (:mod:`ehbench.analysis.claims`), draws what :mod:`ehbench.report.plan`
lists (:mod:`ehbench.report.drawing`) and writes into ``out_dir``: ``figN_<group>.png`` /
``.svg`` for each figure, ``metrics.md``, ``metrics.csv``, ``claims.md`` and
``index.html``. Groups it does not know get a generic force and current figure. A missing
group, a run without traces, an unstable or error run never stops the report: they are
skipped or drawn truncated, with a note.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # before anything draws; the report never needs a display

from ehbench import store  # noqa: E402
from ehbench.analysis import claims as cl  # noqa: E402
from ehbench.report import html, matrix, noisy, tables, tuning_table  # noqa: E402
from ehbench.report.bode import periodic_report  # noqa: E402
from ehbench.report.cases import Reader, set_heading, set_name, verdict_counts  # noqa: E402
from ehbench.report.drawing import Drawn, history_item, save  # noqa: E402
from ehbench.report.plan import Item, plan  # noqa: E402
from ehbench.store import RunRecord  # noqa: E402

Progress = Callable[[str], None]


@dataclass(frozen=True)
class ReportSummary:
    """What a report wrote: the directory, files, claim counts per set, time [s]."""

    out_dir: Path
    files: tuple[Path, ...]
    claims: dict[str, dict[str, int]]
    elapsed_s: float
    notes: tuple[str, ...]


def sampled_figures(f: Any, out_dir: Path, say: Progress) -> list[Drawn]:
    """Morris, Sobol and Monte Carlo figures of the analyses stored in the file
    (ehbench.report.gsa_figures, which reads /analysis and /metrics only)."""
    from ehbench.report import gsa_figures as gsa

    drawn = []
    for a, fig in gsa.analysis_figures(f):
        say(f"drawing {gsa.figure_name(a)}")
        title = fig.get_suptitle()
        drawn.append(save(fig, out_dir, gsa.figure_name(a), title, gsa.caption(a), gsa.notes(a)))
    return drawn


def judge(
    records: Sequence[RunRecord],
    case: Callable[[str], Mapping[str, Any]],
    onset: Mapping[str, Any] | None = None,
) -> tuple[dict[str, cl.CaseInfo], dict[str, cl.Evidence], dict[str, list[cl.ClaimResult]]]:
    """(case info by run id, claim sets, their verdicts) of the listed runs; ``case`` gives
    a run's stored case dict (the nightly history judges with the same CaseInfo.from_case);
    ``onset`` the stored onset gains by claim-set suffix, printed beside C7 and C8."""
    infos = {r.run_id: cl.CaseInfo.from_case(case(r.run_id)) for r in records}
    sets = cl.split_sets(records, infos)
    return infos, sets, {s: cl.evaluate_claims(ev, onset) for s, ev in sets.items()}


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _draw(items: Sequence[Item], say: Progress, notes: list[str]) -> list[Drawn]:
    """Draw the planned items in order; a note for each that has nothing to draw."""
    drawn: list[Drawn] = []
    for k, item in enumerate(items, 1):
        say(f"[{k}/{len(items)}] drawing {item.what}")
        d = item.draw()
        if d is not None:
            it = replace(d.item, claim_set=item.claim_set, parent=item.parent, nav=item.nav)
            drawn.append(Drawn(it, d.files))
        else:
            notes.append(f"{item.what}: nothing to draw")
    return drawn


@dataclass
class _Read:
    """What the report takes from the open file: runs, provenance, case infos, claim sets,
    the figures drawn and the notes."""

    records: list[RunRecord]
    prov: dict[str, Any]
    infos: dict[str, cl.CaseInfo]
    claim_sets: dict[str, list[cl.ClaimResult]]
    drawn: list[Drawn]
    notes: list[str]
    set_headings: dict[str, str]
    maps: list[matrix.MapMatrix]
    periodic_tables: list[tables.Table]
    noise_md: str = ""  #: the claims under sensor noise (ehbench.report.noisy), '' if none
    noise_html: str = ""


def _read_and_draw(
    f: Any,
    results_path: Path,
    out_dir: str | Path | None,
    history_path: str | Path | None,
    say: Progress,
    figures: bool = True,
) -> tuple[Path, _Read]:
    """Read the file, judge the claims, infer the claims map and draw the figures (none with
    ``figures=False``); the output directory."""
    records = store.read_table(f) if "index" in f else []
    prov = store.provenance(f)
    out = Path(out_dir) if out_dir is not None else Path("reports") / str(prov["spec_name"])
    out.mkdir(parents=True, exist_ok=True)
    reader = Reader(f)
    say(f"reading {results_path}: {len(records)} listed runs")
    say("judging the claims of docs/claims.md")
    onset = store.read_onset(f)
    infos, sets, claim_sets = judge(records, reader.case, onset)
    ens, noisy_claims = noisy.judge_noisy(f, records, infos, sets, onset)
    items, notes = plan(reader, records, sets, out)
    if figures:
        drawn = _draw(items, say, notes)
        drawn += sampled_figures(f, out, say)
    else:
        drawn, notes = [], [f"figures not drawn ({len(items)} planned; ehbench report without "
                            "--no-figures draws them)"]  # fmt: skip
    periodic, ptables, pnotes = periodic_report(f, out, say, figures)  # ehbench.report.bode
    drawn += periodic
    notes += pnotes
    if ens and figures:
        say("drawing the sensor-noise figures")
        drawn += noisy.noise_figures(f, ens, sets, out)
    trend = history_item(history_path, out)
    if trend is not None:
        say("drawing the nightly metrics history")
        drawn.append(trend)
    headings = {s: set_heading(s, _first_case(reader, ev)) for s, ev in sets.items() if set_name(s)}
    maps = _claims_map(reader, prov, sets, claim_sets)
    noise = (noisy.noise_markdown(claim_sets, noisy_claims, ens),
             noisy.noise_html(claim_sets, noisy_claims, ens))  # fmt: skip
    return out, _Read(
        records, prov, infos, claim_sets, drawn, notes, headings, maps, ptables, *noise
    )


def _claims_map(
    reader: Reader,
    prov: Mapping[str, Any],
    sets: Mapping[str, cl.Evidence],
    claim_sets: Mapping[str, list[cl.ClaimResult]],
) -> list[matrix.MapMatrix]:
    """The claims-map matrices of the stored spec (ehbench.report.matrix); [] without
    rig variants. The preset's values come from the nominal set's (no keys) first case."""
    if not tables.has_variants(claim_sets):
        return []
    text = str(prov.get("spec_text") or "")
    keys = matrix.variant_keys(text)
    nominal = next((s for s, k in keys.items() if not k and s in sets), None)
    case = _first_case(reader, sets[nominal]) if nominal is not None else None
    return matrix.claims_map(text, claim_sets, matrix.lookup(case) if case else None)


def _first_case(reader: Reader, ev: cl.Evidence) -> Mapping[str, Any] | None:
    """The stored case of a claim set's first run (None for an empty set)."""
    first = next((g[0] for g in ev.groups.values() if g), None)
    return reader.case(first.run_id) if first is not None else None


def _write_files(out: Path, results_path: Path, r: _Read, t_start: float) -> list[Path]:
    """metrics.md, metrics.csv, claims.md and index.html; every file of the report."""
    steps: Mapping[str, float] = {rid: info.step_N for rid, info in r.infos.items()}
    mtables = r.periodic_tables + tables.metric_tables(r.records, steps)
    mtables[:0] = tuning_table.family_tables(r.records, steps)  # the PID rules (pid_rules*)
    files = [p for d in r.drawn for p in d.files]
    files.append(_write(out / "metrics.md", tables.metrics_markdown(mtables, results_path.name)))
    files.append(_write(out / "metrics.csv", tables.metrics_csv(r.records)))
    map_md = matrix.map_markdown(r.maps, r.claim_sets)
    claims_md = tables.claims_markdown(r.claim_sets, results_path.name, map_md)
    files.append(_write(out / "claims.md", claims_md + ("\n" + r.noise_md if r.noise_md else "")))
    if not r.records:
        r.notes.append("the results file lists no runs")
    page = html.Page(
        f"ehbench report: {r.prov.get('spec_name', results_path.stem)}",
        str(results_path),
        time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        r.prov,
        store.status_counts(r.records),
        r.claim_sets,
        [d.item for d in r.drawn],
        mtables,
        r.notes,
        time.perf_counter() - t_start,
        verdict_counts(r.records),
        r.set_headings,
        matrix.map_html(r.maps, r.claim_sets),
        r.noise_html,
    )
    files.append(_write(out / "index.html", html.render(page)))
    return files


def build_report(
    results_path: str | Path,
    out_dir: str | Path | None = None,
    progress: Progress | None = None,
    history_path: str | Path | None = None,
    figures: bool = True,
) -> ReportSummary:
    """Write the report of a results file into ``out_dir`` (default ``reports/<spec>/``).

    Parameters
    ----------
    results_path : path
        An ehbench results file (HDF5); only read.
    out_dir : path, optional
        Output directory, created if needed; files of a previous report are overwritten.
    progress : callable, optional
        Called with one line of text per item as it is drawn or written.
    history_path : path, optional
        A nightly metrics history (JSON lines); its trend figure is added when it has lines.
    figures : bool
        Draw the figures (default); False writes the tables, the claims and the claims map
        only (fast for a study of many claim sets, e.g. experiments/claims_map.yaml).

    Returns
    -------
    ReportSummary
    """
    t_start = time.perf_counter()
    say = progress or (lambda _msg: None)
    results_path = Path(results_path)
    with store.open_results(results_path) as f:
        out, read = _read_and_draw(f, results_path, out_dir, history_path, say, figures)
    say("writing metrics.md, metrics.csv, claims.md, index.html")
    files = _write_files(out, results_path, read, t_start)
    return ReportSummary(
        out,
        tuple(files),
        {s: cl.counts(r) for s, r in read.claim_sets.items()},
        time.perf_counter() - t_start,
        tuple(read.notes),
    )
