"""Checks on a study: ``onset``, ``regress`` and ``baseline update`` (ehbench.tune.onset,
ehbench.analysis.regress, .history)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from ehbench.cli._app import JsonOpt, MdOpt, ResultsArg, SetOpt, app, fail, out_opt, sub_app


@app.command()
def onset(
    spec: Annotated[
        Path,
        typer.Argument(
            metavar="SPEC", help="Study spec (YAML) with a ko group (ko_alt, ko@<variant> too)."
        ),
    ],
    out: Annotated[
        Path | None, out_opt("Store the results in /onset of this results file.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON, by set suffix.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Search again, even if stored.")] = False,
    set_: SetOpt = None,
) -> None:
    """The onset gain k_onset of the NLC for each claim set (ko, ko_alt, ko@<variant>): the
    smallest k_o that overshoots by more than 2 % or oscillates or is not ok, bisected to 1 %
    (docs/onset.md)."""
    import time

    from ehbench.store import ResultsError, inspect_output, lock, read_onset, write_onset
    from ehbench.store.layout import check_suffix
    from ehbench.study.spec import load_spec

    loaded = load_spec(spec, set_ or [])
    templates = _onset_templates(loaded)
    t0, written = time.perf_counter(), False
    if out is None:
        results, reused = _onset_results(templates, {})
    else:
        check_suffix(out, "-o")
        info = inspect_output(out)
        if info is None:
            raise ResultsError(f"{out}: no such results file (run the study first: "
                               f"ehbench run {spec} -o {out})")  # fmt: skip
        if info["spec_name"] != loaded.name:
            raise ResultsError(f"{out}: made from spec {info['spec_name']!r}, not {loaded.name!r}")
        with lock(out):
            stored = {} if force else read_onset(out)
            results, reused = _onset_results(templates, stored)
            written = reused != set(results) or set(stored) != set(results)
            if written:  # all reused and nothing else stored: the file stays as it is
                write_onset(out, results)
    if as_json:
        typer.echo(json.dumps({k: r.to_json() for k, r in results.items()}, indent=2))
        return
    for suffix, r in results.items():
        typer.echo("\n".join(r.lines()))
        if suffix in reused:
            typer.echo("  (stored result reused: same template and criterion; --force to redo)")
    where = "" if out is None else f"; {'written to' if written else 'unchanged:'} {out}:/onset"
    typer.echo(f"onset: {time.perf_counter() - t0:.1f} s{where}")


def _onset_templates(loaded: Any) -> dict[str, tuple[str, Any]]:
    """Claim-set suffix -> (ko group name, template Case) of a spec, for every claim set with
    a ko group: '' and '_alt' first, then the rig variants (``ko@<variant>``,
    ``ko_alt@<variant>``) in spec order; OnsetError if none."""
    from ehbench.analysis.claims import SET_SUFFIXES, parse_set
    from ehbench.study.groups import expand
    from ehbench.tune.onset import OnsetError, template_of

    members: dict[str, list[Any]] = {s: [] for s in SET_SUFFIXES}
    for c in expand(loaded):
        parsed = parse_set(c.study)
        if parsed is not None and parsed[0] == "ko":
            members.setdefault(parsed[1], []).append(c.case)
    templates = {
        suffix: (f"ko{suffix}", template_of(cases, f"ko{suffix}"))
        for suffix, cases in members.items()
        if cases
    }
    if not templates:
        groups = " or ".join(f"'ko{s}'" for s in SET_SUFFIXES)
        raise OnsetError(
            f"spec {loaded.name!r}: no group {groups} (or ko@<variant>) varying controller.k_o"
        )
    return templates


def _onset_results(templates: dict, stored: dict) -> tuple[dict, set[str]]:
    """The onset result of each template (a stored one reused if its template run id and
    criterion match), and the suffixes reused."""
    from ehbench.store import OnsetResult
    from ehbench.tune.onset import CRITERION, K_START, find_onset, with_gain

    results, reused = {}, set()
    for suffix, (group, template) in templates.items():
        old = stored.get(suffix)
        run_id = with_gain(template, K_START).run_id()
        if old is not None and old.template_run_id == run_id and old.criterion == CRITERION:
            results[suffix] = old
            reused.add(suffix)
            continue
        fields = find_onset(template).fields()
        results[suffix] = OnsetResult(**fields, suffix=suffix, group=group)  # type: ignore[arg-type]
    return results, reused


BaselineOpt = Annotated[
    Path,
    typer.Option(
        "--baseline", metavar="PATH", help="Baseline file (JSON), e.g. baselines/smoke.json."
    ),
]


@app.command(also=(OSError,))
def regress(
    results: ResultsArg,
    baseline: BaselineOpt,
    as_md: MdOpt = False,
    as_json: JsonOpt = False,
    show_all: Annotated[
        bool, typer.Option("--all", help="Every comparison, not only the failures.")
    ] = False,
    history: Annotated[
        Path | None,
        typer.Option(
            "--history",
            metavar="PATH",
            help="Append a line (date, commit, verdict, headline metrics) to this history.",
        ),
    ] = None,
    trend: Annotated[
        Path | None,
        typer.Option(
            "--trend",
            metavar="PATH",
            help="Draw the history's trend figure here (PNG and SVG); needs --history.",
        ),
    ] = None,
) -> None:
    """Compare results with a baseline: exit 0 pass, 1 regression, 2 error (docs/regression.md)."""
    from ehbench.analysis.history import record
    from ehbench.analysis.regress import FORMATS, regress_files

    if as_md and as_json:
        fail("--md and --json: choose one output format")
    if trend is not None and history is None:
        fail("--trend: needs --history (the figure is drawn from the history)")
    comparison, runs, prov = regress_files(results, baseline)
    fmt = FORMATS["md" if as_md else "json" if as_json else "text"]
    typer.echo(fmt(comparison, str(results), str(baseline), show_all), nl=False)
    if history is not None:
        record(history, trend, results, runs, prov, comparison, str(baseline))
    raise typer.Exit(0 if comparison.passed else 1)


baseline_app = sub_app("Regression baselines (docs/regression.md).")
app.add_typer(baseline_app, name="baseline")


@baseline_app.command("update", also=(OSError,))
def baseline_update(
    results: ResultsArg,
    baseline: BaselineOpt,
) -> None:
    """Write the baseline from a results file (full precision, tolerances kept); say what
    changed."""
    from ehbench.analysis.regress import update_file

    lines = update_file(results, baseline)
    typer.echo(f"{baseline}: updated from {results}")
    for line in lines:
        typer.echo(f"  {line}")
