"""The ``ehbench`` command line: each command translates its arguments into one library call.

Bad input (a spec, an override, a path) prints one line ``ehbench: error: ...`` naming the key
path and what was expected, and exits with code 2 (1 for a run that could not go on); no
traceback. One handler does it for every command: any :class:`ehbench.core.errors.EhbenchError`
(exit code: its ``exit_code``), and the foreign errors a command names in ``also=``.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from ehbench.core.errors import EhbenchError

F = TypeVar("F", bound=Callable[..., Any])


def reported(fn: F, also: tuple[type[Exception], ...] = ()) -> F:
    """The command with its errors reported on one line: ``ehbench: error: <message>`` on
    stderr, exit code ``exc.exit_code`` (2 for the foreign errors in ``also``)."""

    @functools.wraps(fn)
    def command(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except typer.Exit:  # a RuntimeError too: not one of also's
            raise
        except (EhbenchError, *also) as exc:
            typer.echo(f"ehbench: error: {exc}", err=True)
            raise typer.Exit(exc.exit_code if isinstance(exc, EhbenchError) else 2) from None

    return command  # type: ignore[return-value]


class _Typer(typer.Typer):
    """A Typer whose commands report their errors through :func:`reported`."""

    def command(  # type: ignore[override]
        self, *args: Any, also: tuple[type[Exception], ...] = (), **kwargs: Any
    ) -> Callable[[F], F]:
        register = super().command(*args, **kwargs)

        def decorator(fn: F) -> F:
            register(reported(fn, also))
            return fn

        return decorator


app = _Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Simulated electrohydraulic force-control rig: run, study, report, regress.",
)


@app.callback()
def _root() -> None:
    """Simulated electrohydraulic force-control rig: run, study, report, regress."""


SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a spec value: key.path=value (repeatable)."),
]


def fail(message: str) -> None:
    """One-line error on stderr, exit code 2."""
    typer.echo(f"ehbench: error: {message}", err=True)
    raise typer.Exit(2)


def _jsonable(metrics: dict[str, float]) -> dict[str, float | None]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in metrics.items()}  # fmt: skip


@app.command()
def simulate(
    spec: Annotated[Path, typer.Argument(help="Experiment spec (YAML); its base case is run.")],
    set_: SetOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print status and metrics as JSON.")] = (
        False
    ),
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the trajectory (.npz or .csv).")
    ] = None,
) -> None:
    """Run one case (the spec's base case) and print its step metrics."""
    from ehbench.sim.evaluate import evaluate, write_trajectory
    from ehbench.study.spec import load_spec

    case = load_spec(spec, set_ or []).base
    if out is not None and out.suffix not in (".npz", ".csv"):
        fail(f"--out {out}: expected a .npz or .csv file")
    traj, metrics = evaluate(case)
    if out is not None:
        write_trajectory(traj, out)
    if as_json:
        typer.echo(json.dumps({"status": traj.status, "metrics": _jsonable(metrics)}, indent=2))
        return
    typer.echo(f"status: {traj.status}  ({traj.data.shape[0]}/{traj.n_planned} samples)")
    for key, value in metrics.items():
        typer.echo(f"  {key:24s} {value:.6g}")


@app.command()
def tune(
    spec: Annotated[Path, typer.Argument(help="Experiment spec (YAML): rig, reference, model.")],
    controller: Annotated[str, typer.Option("--controller", help="Controller to tune: pid, lsfi.")],
    out: Annotated[Path | None, typer.Option("--out", help="Also write the YAML here.")] = None,
    set_: SetOpt = None,
) -> None:
    """Tune a controller on the spec's base case (criteria: see ehbench.tune); print YAML."""
    from ehbench.study.spec import load_spec
    from ehbench.tune import TUNERS, provenance, result_yaml

    if controller not in TUNERS:
        fail(f"--controller {controller!r}: only {', '.join(map(repr, TUNERS))} can be tuned")
    sets = "".join(f" --set {item}" for item in set_ or [])
    command = f"ehbench tune {spec} --controller {controller}{sets}"
    loaded = load_spec(spec, set_ or [])
    result = TUNERS[controller](loaded.base)
    text = result_yaml(result, command, provenance(loaded, command))
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    typer.echo(text, nl=False)
    if not result.feasible:
        typer.echo("ehbench: the tuned gains violate the constraints", err=True)
        raise typer.Exit(1)


# --- studies: validate, run, analyse, metrics, show (ehbench.study, ehbench.console) ---


MaxCasesOpt = Annotated[
    int,
    typer.Option("--max-cases", min=1, help="Refuse a study that expands to more cases than this."),
]


@app.command()
def validate(
    spec: Annotated[Path, typer.Argument(help="Study spec (YAML).")],
    set_: SetOpt = None,
    max_cases: MaxCasesOpt = 1_000_000,
) -> None:
    """Check a spec strictly and list its cases: how many, and a table of them."""
    from ehbench.console import print_cases
    from ehbench.study.groups import expand
    from ehbench.study.spec import load_spec

    loaded = load_spec(spec, set_ or [], max_cases)
    print_cases(loaded, expand(loaded))


ResultsArg = Annotated[Path, typer.Argument(help="Results file (HDF5).")]
OutOpt = Annotated[
    Path | None, typer.Option("-o", "--out", help="Results file [results/<spec name>.h5].")
]
JobsOpt = Annotated[
    int, typer.Option("-j", "--jobs", help="Workers: N; -1 all cores; 0 auto (serial if short).")
]
ForceOpt = Annotated[
    bool, typer.Option("--force", help="Rerun every case; overwrite an output of another spec.")
]
CommitOpt = Annotated[
    float, typer.Option("--commit-every", help="Seconds between commits of the results file.")
]
SchedulerOpt = Annotated[
    str,
    typer.Option(
        "--scheduler",
        help="dask scheduler address (tcp://host:8786); without it, a local cluster of -j workers.",
    ),
]


def analyse_sampled(spec: Any, out: Path) -> list[str]:
    """The analysis step after a completed run: store the analyses of the spec's sampled
    groups that are missing or stale (:func:`ehbench.analysis.gsa.refresh`, under the
    output's lock); returns the studies written."""
    from ehbench.analysis import gsa
    from ehbench.store import lock

    designs = gsa.designs_of(spec)
    if not designs:
        return []
    with lock(out):
        return gsa.refresh(out, designs)


@app.command(also=(ValueError,))
def run(
    spec: Annotated[Path, typer.Argument(help="Study spec (YAML).")],
    out: OutOpt = None,
    jobs: JobsOpt = 0,
    set_: SetOpt = None,
    force: ForceOpt = False,
    fail_fast: Annotated[bool, typer.Option("--fail-fast", help="Stop at the first error.")] = (
        False
    ),
    traces: Annotated[str, typer.Option("--traces", help="full | decimated | none.")] = "full",
    channels: Annotated[str, typer.Option("--channels", help="core | all.")] = "core",
    float32: Annotated[bool, typer.Option("--float32", help="Store traces as float32.")] = False,
    chunk: Annotated[int, typer.Option("--chunk", help="Cases per task (0: auto).")] = 0,
    commit_every: CommitOpt = 120.0,
    backend: Annotated[str, typer.Option("--backend", help="loky (this machine) | dask.")] = "loky",
    scheduler: SchedulerOpt = "",
    max_cases: MaxCasesOpt = 1_000_000,
) -> None:
    """Run a study: every case not yet in the results file, on all cores; resumable."""
    import signal

    from ehbench.console import RichProgress, print_summary
    from ehbench.store import TraceOptions
    from ehbench.store.layout import check_writable
    from ehbench.study.backends import check
    from ehbench.study.groups import check_size
    from ehbench.study.runner import RunOptions, run_study
    from ehbench.study.spec import load_spec

    loaded = load_spec(spec, set_ or [], max_cases)
    check_size(loaded)  # before the output is touched
    trace_opts = TraceOptions(traces, channels, float32)  # ValueError: reported (also=)
    opts = RunOptions(jobs, force, fail_fast, trace_opts, chunk, commit_every, backend, scheduler)
    check(backend, scheduler)
    target = out if out is not None else Path("results") / f"{loaded.name}.h5"
    check_writable(target, "-o" if out is not None else "output")

    def _interrupt(*_: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _interrupt)  # a terminated job stops like Ctrl-C
    try:
        summary = run_study(loaded, target, opts, RichProgress())
        if not (summary.interrupted or summary.stopped):
            analyse_sampled(loaded, target)
    except KeyboardInterrupt:
        typer.echo("ehbench: interrupted; finished runs are kept, run again to go on", err=True)
        raise typer.Exit(130) from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    print_summary(summary)
    raise typer.Exit(summary.exit_code)


@app.command(also=(ImportError,))
def analyse(
    results: Annotated[
        Path, typer.Argument(help="Results file (HDF5) of a study with sampled groups.")
    ],  # fmt: skip
    study: Annotated[
        list[str] | None, typer.Option("--study", help="Only this sampled study (repeatable).")
    ] = None,  # fmt: skip
    metric: Annotated[
        list[str] | None,
        typer.Option(
            "--metric", help="Analyse this metric (repeatable) instead of the group's metrics."
        ),
    ] = None,  # fmt: skip
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Morris / Sobol indices and Monte Carlo summaries of the sampled studies, from the stored
    metrics; stored in /analysis of the file and printed (docs/spec-format.md)."""
    from ehbench.analysis.gsa import analyse_file, format_analyses

    analyses = analyse_file(results, study or [], metric or [])
    if not analyses:
        fail(f"{results}: no sampled (monte_carlo, sensitivity) study to analyse")
    if as_json:
        typer.echo(json.dumps([a.to_json() for a in analyses], indent=2))
    else:
        typer.echo(format_analyses(analyses))


@app.command()
def metrics(
    results: ResultsArg,
    as_json: Annotated[bool, typer.Option("--json", help="A JSON list of runs.")] = False,
    as_csv: Annotated[bool, typer.Option("--csv", help="CSV, one row per case.")] = False,
    as_md: Annotated[bool, typer.Option("--md", help="Markdown tables per study.")] = False,
    study: Annotated[str | None, typer.Option("--study", help="Only this study.")] = None,
) -> None:
    """Print the metrics of a results file (a table, or JSON / CSV / Markdown)."""
    from ehbench.console import print_metrics

    chosen = [name for name, on in (("json", as_json), ("csv", as_csv), ("md", as_md)) if on]
    if len(chosen) > 1:
        fail(f"--{' and --'.join(chosen)}: choose one output format")
    print_metrics(results, chosen[0] if chosen else "table", study)


@app.command()
def show(results: ResultsArg) -> None:
    """What a results file holds: studies, counts by status, provenance."""
    from ehbench.console import print_show

    print_show(results)


@app.command(also=(OSError,))
def report(
    results: ResultsArg,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: reports/<spec name>/]."),
    ] = None,  # fmt: skip
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help="No progress lines.")] = False,
    history: Annotated[
        Path | None,
        typer.Option(
            "--history", help="Add the trend figure of this nightly metrics history (JSON lines)."
        ),
    ] = None,  # fmt: skip
) -> None:
    """Figures (Figs 4-8, sensitivity), metric tables, the claims table and index.html from a
    results file; reads the file only, never simulates (docs/report.md)."""
    from ehbench.report.build import build_report

    def progress(line: str) -> None:
        if not quiet:
            typer.echo(f"report: {line}")

    s = build_report(results, out, progress, history)
    verdicts = "; ".join(f"claims{k or ''}: {v['holds']} hold, {v['does not hold']} do not, "
                         f"{v['undecided']} undecided" for k, v in s.claims.items())  # fmt: skip
    typer.echo(f"report: {s.out_dir / 'index.html'} ({len(s.files)} files, {s.elapsed_s:.1f} s)"
               f"{'; ' + verdicts if verdicts else ''}")  # fmt: skip


@app.command()
def onset(
    spec: Annotated[Path, typer.Argument(help="Study spec (YAML) with a ko group (ko_alt too).")],
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Store the results in /onset of this results file."),
    ] = None,  # fmt: skip
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON, by set suffix.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Search again, even if stored.")] = False,
    set_: SetOpt = None,
) -> None:
    """The onset gain k_onset of the NLC for each claim set: the smallest k_o that overshoots
    by more than 2 % or oscillates or is not ok, bisected to 1 % (docs/onset.md)."""
    import time

    from ehbench.store import ResultsError, inspect_output, lock, read_onset, write_onset
    from ehbench.study.spec import load_spec

    loaded = load_spec(spec, set_ or [])
    templates = _onset_templates(loaded)
    t0, written = time.perf_counter(), False
    if out is None:
        results, reused = _onset_results(templates, {})
    else:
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
    """Claim-set suffix -> (ko group name, template Case) of a spec; OnsetError if none."""
    from ehbench.analysis.claims import SET_SUFFIXES
    from ehbench.study.groups import expand
    from ehbench.tune.onset import OnsetError, template_of

    cases = expand(loaded)
    templates = {}
    for suffix in SET_SUFFIXES:
        members = [c.case for c in cases if c.study == f"ko{suffix}"]
        if members:
            templates[suffix] = (f"ko{suffix}", template_of(members, f"ko{suffix}"))
    if not templates:
        groups = " or ".join(f"'ko{s}'" for s in SET_SUFFIXES)
        raise OnsetError(f"spec {loaded.name!r}: no group {groups} (varying controller.k_o)")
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


# --- regression: regress, baseline update (ehbench.analysis.regress, .history) ---

BaselineOpt = Annotated[Path, typer.Option("--baseline", help="Baseline file (JSON), e.g. "
                                           "baselines/smoke.json.")]  # fmt: skip


@app.command(also=(OSError,))
def regress(
    results: ResultsArg,
    baseline: BaselineOpt,
    as_md: Annotated[bool, typer.Option("--md", help="Markdown output.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="JSON output.")] = False,
    show_all: Annotated[
        bool, typer.Option("--all", help="Every comparison, not only the failures.")
    ] = False,  # fmt: skip
    history: Annotated[
        Path | None,
        typer.Option(
            "--history",
            help="Append a line (date, commit, verdict, headline metrics) to this history.",
        ),
    ] = None,  # fmt: skip
    trend: Annotated[
        Path | None,
        typer.Option(
            "--trend", help="Draw the history's trend figure here (PNG and SVG); needs --history."
        ),
    ] = None,  # fmt: skip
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


baseline_app = _Typer(no_args_is_help=True, help="Regression baselines (docs/regression.md).")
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


# an experiment that failed (RuntimeError) or a hold too short (ValueError): one line, exit 2
@app.command(also=(RuntimeError, ValueError))
def identify(
    spec: Annotated[Path, typer.Argument(help="Identification spec (experiments/identify.yaml).")],
    out: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--out",
            help="Parameter file (YAML) "
            "[default: results/<name>.model.yaml]; the table "
            "(.md, .json) and residuals (.npz) go beside it.",
        ),
    ] = None,  # fmt: skip
    set_: SetOpt = None,
) -> None:
    """Grey-box identification of beta_e, Cv and C_L from position chirps (paper appendix)."""
    from ehbench.identify import format_table, identify, load_identify_spec, write_outputs

    loaded = load_identify_spec(spec, set_ or [])
    if out is not None and out.suffix not in (".yaml", ".yml"):
        fail(f"--out {out}: expected a .yaml file")
    result = identify(loaded)
    paths = write_outputs(result, out or Path("results") / f"{loaded.name}.model.yaml")
    typer.echo(format_table(result))
    typer.echo("wrote " + ", ".join(str(p) for p in paths.values()))


def main(argv: list[str] | None = None) -> Any:
    """Console entry point."""
    return app(args=argv, standalone_mode=True)
