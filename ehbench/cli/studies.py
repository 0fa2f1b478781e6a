"""Studies: ``validate``, ``run`` and ``analyse`` (ehbench.study, ehbench.console)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from ehbench.cli._app import (
    JsonOpt,
    MaxCasesOpt,
    QuietOpt,
    SetOpt,
    SpecArg,
    app,
    fail,
    out_opt,
)

#: ``-j 0`` uses the cores when the kernel time they save exceeds this start-up [s]
#: (ehbench.study.schedule.WORKER_START_S; tests/test_cli_conventions.py keeps them equal)
WORKER_START_HELP_S = 0.5

OutOpt = Annotated[Path | None, out_opt("Results file (.h5) [default: results/<spec name>.h5].")]
JobsOpt = Annotated[
    int,
    typer.Option(
        "-j",
        "--jobs",
        metavar="N",
        help=f"Workers: N; -1 all cores, -2 all but one; 0 auto: all cores when the "
        f"estimated kernel time they save exceeds the workers' start-up "
        f"({WORKER_START_HELP_S:g} s), else this process alone.",
    ),
]
ForceOpt = Annotated[
    bool, typer.Option("--force", help="Rerun every case; overwrite an output of another spec.")
]
PruneOpt = Annotated[
    bool,
    typer.Option(
        "--prune",
        help="Delete the stored runs no longer in the spec (kept as stale without it).",
    ),
]
CommitOpt = Annotated[
    float,
    typer.Option("--commit-every", metavar="SECONDS", help="Time between commits of the file."),
]
SchedulerOpt = Annotated[
    str,
    typer.Option(
        "--scheduler",
        metavar="ADDRESS",
        help="dask scheduler address (tcp://host:8786); without it, a local cluster of -j workers.",
    ),
]


@app.command()
def validate(spec: SpecArg, set_: SetOpt = None, max_cases: MaxCasesOpt = 1_000_000) -> None:
    """Check a spec strictly and list its cases: how many, and a table of them."""
    from ehbench.console import print_cases
    from ehbench.study.groups import expand
    from ehbench.study.spec import load_spec

    loaded = load_spec(spec, set_ or [], max_cases)
    print_cases(loaded, expand(loaded))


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


def analyse_periodic(out: Path) -> bool:
    """The frequency response and cyclic metrics of a file's periodic runs into its
    ``/frequency_response`` group (:mod:`ehbench.analysis.frequency`); False if it has none."""
    from ehbench.analysis.frequency import store_analysis

    return store_analysis(out) is not None


@app.command(also=(ValueError,))
def run(
    spec: SpecArg,
    out: OutOpt = None,
    jobs: JobsOpt = 0,
    set_: SetOpt = None,
    force: ForceOpt = False,
    prune: PruneOpt = False,
    fail_fast: Annotated[bool, typer.Option("--fail-fast", help="Stop at the first error.")] = (
        False
    ),
    traces: Annotated[
        str, typer.Option("--traces", metavar="full|decimated|none", help="Traces to store.")
    ] = "full",
    channels: Annotated[
        str, typer.Option("--channels", metavar="core|all", help="Channels to store.")
    ] = "core",
    float32: Annotated[bool, typer.Option("--float32", help="Store traces as float32.")] = False,
    codec: Annotated[
        str,
        typer.Option(
            "--codec",
            metavar="lz4|zlib",
            help="Trace codec: lz4 (Blosc, fast; plain h5py needs `import "
            "hdf5plugin`) or zlib (any HDF5 reader).",
        ),
    ] = "lz4",  # fmt: skip
    chunk: Annotated[
        int, typer.Option("--chunk", metavar="N", help="Cases per task (0: auto).")
    ] = 0,
    commit_every: CommitOpt = 120.0,
    backend: Annotated[
        str, typer.Option("--backend", metavar="loky|dask", help="loky: this machine; dask.")
    ] = "loky",
    scheduler: SchedulerOpt = "",
    max_cases: MaxCasesOpt = 1_000_000,
    quiet: QuietOpt = False,
) -> None:
    """Run a study: every case not yet in the results file, in parallel (-j); resumable."""
    import signal

    if backend == "loky" and jobs != 1:  # the workers' fork server starts while we read
        from ehbench.study.worker_start import start_server  # no joblib, numba yet

        start_server()

    from ehbench.console import RichProgress, print_summary
    from ehbench.store import TraceOptions
    from ehbench.store.layout import check_writable
    from ehbench.study.backends import check
    from ehbench.study.groups import check_size
    from ehbench.study.loky_stream import prestart_for
    from ehbench.study.options import RunOptions
    from ehbench.study.spec import load_spec

    loaded = load_spec(spec, set_ or [], max_cases)
    check_size(loaded)  # before the output is touched
    trace_opts = TraceOptions(traces, channels, float32, codec)  # ValueError: reported (also=)
    opts = RunOptions(n_jobs=jobs, force=force, fail_fast=fail_fast, traces=trace_opts,
                      chunk_size=chunk, commit_every=commit_every, backend=backend,
                      scheduler=scheduler, prune=prune)  # fmt: skip
    check(backend, scheduler)
    target = out if out is not None else Path("results") / f"{loaded.name}.h5"
    check_writable(target, "-o" if out is not None else "output")
    prestart_for(loaded, target, opts)  # the workers import while this process does
    from ehbench.study.runner import run_study

    def _interrupt(*_: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _interrupt)  # a terminated job stops like Ctrl-C
    try:
        summary = run_study(loaded, target, opts, None if quiet else RichProgress())
        if not (summary.interrupted or summary.stopped):
            analyse_sampled(loaded, target)
            analyse_periodic(target)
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
        Path,
        typer.Argument(
            metavar="RESULTS", help="Results file (HDF5) of a study with sampled or periodic runs."
        ),
    ],
    study: Annotated[
        list[str] | None,
        typer.Option("--study", metavar="NAME", help="Only this sampled study (repeatable)."),
    ] = None,
    metric: Annotated[
        list[str] | None,
        typer.Option(
            "--metric",
            metavar="KEY",
            help="Analyse this metric (repeatable) instead of the group's metrics.",
        ),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Morris / Sobol indices and Monte Carlo summaries of the sampled studies, from the stored
    metrics; the frequency response (-3 dB bandwidth, 45/90 deg lag frequencies, the
    python-control cross-check) and the cyclic metrics of the periodic runs, from the stored
    traces. Stored in /analysis and /frequency_response of the file and printed
    (docs/spec-format.md, docs/metrics.md)."""
    from ehbench.analysis.frequency import format_frequency, store_analysis
    from ehbench.analysis.gsa import analyse_file, format_analyses
    from ehbench.store.frequency_io import plain

    analyses = analyse_file(results, study or [], metric or [])
    periodic = store_analysis(results) if not (study or metric) else None
    if not analyses and periodic is None:
        fail(
            f"{results}: no sampled (monte_carlo, sensitivity), frequency-response or sine "
            f"study to analyse"
        )
    if as_json:
        doc: Any = [a.to_json() for a in analyses]
        if periodic is not None:  # NaN as null, as stored
            doc = {"sampled": doc, "periodic": plain(periodic)}
        typer.echo(json.dumps(doc, indent=2))
    else:
        text = [format_analyses(analyses)] if analyses else []
        typer.echo("\n\n".join(text + ([format_frequency(periodic)] if periodic else [])))
