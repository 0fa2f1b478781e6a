"""Reading a results file: ``metrics``, ``show`` and ``report`` (ehbench.console,
ehbench.report)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ehbench.cli._app import (
    QuietOpt,
    ResultsArg,
    SalvageOpt,
    StudyOpt,
    app,
    one_format,
    out_opt,
)


def salvage(results: Path, out: Path) -> None:
    """``--salvage OUT``: what :func:`ehbench.store.salvage` could copy, printed."""
    from ehbench import store

    for line in store.salvage(results, out).lines():
        typer.echo(line)


@app.command()
def metrics(
    results: ResultsArg,
    as_json: Annotated[bool, typer.Option("--json", help="A JSON list of runs.")] = False,
    as_csv: Annotated[
        bool,
        typer.Option(
            "--csv", help="CSV, one row per case: every parameter (unit in the name), metrics."
        ),
    ] = False,
    as_md: Annotated[bool, typer.Option("--md", help="Markdown tables per study.")] = False,
    study: StudyOpt = None,
    salvage_to: SalvageOpt = None,
) -> None:
    """Print the metrics of a results file (a table, or JSON / CSV / Markdown); without a
    terminal the table is tab-separated."""
    from ehbench.console import print_metrics

    fmt = one_format(json=as_json, csv=as_csv, md=as_md)
    if salvage_to is not None:
        salvage(results, salvage_to)
        return
    print_metrics(results, fmt or "table", study or [])


@app.command()
def show(
    results: ResultsArg,
    config: Annotated[
        str | None,
        typer.Option(
            "--config", metavar="RUN_ID", help="Print the fully resolved case of a run (YAML)."
        ),
    ] = None,
    salvage_to: SalvageOpt = None,
) -> None:
    """What a results file holds: studies, counts by status, provenance."""
    if salvage_to is not None:
        salvage(results, salvage_to)
        return
    if config is not None:
        from ehbench.cli.single import case_yaml
        from ehbench.store import read_case

        typer.echo(case_yaml(read_case(results, config), f"{results}: run {config}"), nl=False)
        return
    from ehbench.console import print_show

    print_show(results)


@app.command(also=(OSError,))
def report(
    results: ResultsArg,
    out: Annotated[
        Path | None, out_opt("Output directory [default: reports/<spec name>/].")
    ] = None,
    quiet: QuietOpt = False,
    history: Annotated[
        Path | None,
        typer.Option(
            "--history",
            metavar="PATH",
            help="Add the trend figure of this nightly metrics history (JSON lines).",
        ),
    ] = None,
    no_figures: Annotated[
        bool,
        typer.Option(
            "--no-figures", help="Tables, claims and the claims map only: draw no figure."
        ),
    ] = False,
) -> None:
    """Figures (Figs 4-8, sensitivity), metric tables, the claims table and index.html from a
    results file; reads the file only, never simulates (docs/report.md)."""
    from ehbench.report.build import build_report

    def progress(line: str) -> None:
        if not quiet:
            typer.echo(f"report: {line}")

    s = build_report(results, out, progress, history, figures=not no_figures)
    verdicts = "; ".join(f"claims{k or ''}: {v['holds']} hold, {v['does not hold']} do not, "
                         f"{v['undecided']} undecided" for k, v in s.claims.items())  # fmt: skip
    typer.echo(f"report: {s.out_dir / 'index.html'} ({len(s.files)} files, {s.elapsed_s:.1f} s)"
               f"{'; ' + verdicts if verdicts else ''}")  # fmt: skip
