"""One case at a time: ``simulate``, ``tune`` and ``identify``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from ehbench.cli._app import SetOpt, app, fail, out_opt


def _jsonable(metrics: dict[str, float]) -> dict[str, float | None]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in metrics.items()}  # fmt: skip


def case_yaml(case: dict[str, Any], title: str) -> str:
    """A resolved case (``Case.to_dict()``, SI units) as YAML under a comment line."""
    import yaml

    body = yaml.safe_dump(case, sort_keys=False, default_flow_style=False)
    return f"# {title}; values in SI units (docs/spec-format.md)\n{body}"


@app.command()
def simulate(
    spec: Annotated[
        Path, typer.Argument(metavar="SPEC", help="Experiment spec (YAML); its base case is run.")
    ],
    set_: SetOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print status and metrics as JSON.")] = (
        False
    ),
    out: Annotated[Path | None, out_opt("Write the trajectory (.npz or .csv).")] = None,
    dry_run: Annotated[
        bool, typer.Option("--dry-run", help="Print the resolved case (YAML); do not run it.")
    ] = False,
) -> None:
    """Run one case (the spec's base case) and print its step metrics."""
    from ehbench.study.spec import load_spec

    case = load_spec(spec, set_ or []).base
    if dry_run:
        typer.echo(case_yaml(case.to_dict(), f"{spec}: the base case, run id {case.run_id()}"),
                   nl=False)  # fmt: skip
        return
    if out is not None and out.suffix not in (".npz", ".csv"):
        fail(f"--out {out}: expected a .npz or .csv file")
    from ehbench.sim.evaluate import evaluate, write_trajectory

    traj, metrics = evaluate(case)
    if out is not None:
        write_trajectory(traj, out)
    if as_json:
        typer.echo(json.dumps({"status": traj.status, "metrics": _jsonable(metrics)}, indent=2))
        return
    typer.echo(f"status: {traj.status}  ({traj.data.shape[0]}/{traj.n_planned} samples)")
    for key, value in metrics.items():
        typer.echo(f"  {key:24s} {value:.6g}")


# a plant test that cannot be run or read (RuntimeError): one line, exit 2
@app.command(also=(RuntimeError,))
def tune(
    spec: Annotated[
        Path, typer.Argument(metavar="SPEC", help="Experiment spec (YAML): rig, reference, model.")
    ],
    controller: Annotated[
        str, typer.Option("--controller", metavar="NAME", help="Controller to tune: pid, lsfi.")
    ],
    out: Annotated[Path | None, out_opt("Also write the YAML here.")] = None,
    rule: Annotated[
        str | None,
        typer.Option(
            "--rule",
            metavar="RULE",
            help="PID tuning rule: simc, tyreus-luyben, min-itae (default for "
            "--controller pid: simc, the default PID; docs/controllers.md).",
        ),  # fmt: skip
    ] = None,
    set_: SetOpt = None,
) -> None:
    """Tune a controller on the spec's base case (criteria: see ehbench.tune); print YAML."""
    from ehbench.study.spec import load_spec
    from ehbench.tune import RULES, TUNERS, provenance, result_yaml, tune_pid_by

    if controller not in TUNERS:
        fail(f"--controller {controller!r}: only {', '.join(map(repr, TUNERS))} can be tuned")
    if rule is not None and controller != "pid":
        fail(f"--rule {rule!r}: a PID tuning rule, for --controller pid only")
    if rule is not None and rule not in RULES:
        fail(f"--rule {rule!r}: expected one of {', '.join(RULES)}")
    if controller == "pid" and rule is None:
        rule = "simc"  # the rule of the default PID (PIDParams, make tune)
    sets = "".join(f" --set {item}" for item in set_ or [])
    command = (
        f"ehbench tune {spec} --controller {controller}{' --rule ' + rule if rule else ''}{sets}"
    )
    loaded = load_spec(spec, set_ or [])
    if rule is not None:
        result = tune_pid_by(loaded.base, rule)
    else:
        result = TUNERS[controller](loaded.base)
    text = result_yaml(result, command, provenance(loaded, command))
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    typer.echo(text, nl=False)
    if not result.feasible:
        typer.echo("ehbench: the tuned gains violate the constraints", err=True)
        raise typer.Exit(1)


# an experiment that failed (RuntimeError) or a hold too short (ValueError): one line, exit 2
@app.command(also=(RuntimeError, ValueError))
def identify(
    spec: Annotated[
        Path,
        typer.Argument(metavar="SPEC", help="Identification spec (experiments/identify.yaml)."),
    ],
    out: Annotated[
        Path | None,
        out_opt(
            "Parameter file (YAML) [default: results/<name>.model.yaml]; the table "
            "(.md, .json) and residuals (.npz) go beside it."
        ),
    ] = None,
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
