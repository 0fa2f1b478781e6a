"""The command line's conventions (docs/cli.md): help, flags, fast start, tables, and the
commands of issue 15: ``show --config``, ``simulate --dry-run``, ``diff``, ``metrics --csv``
with every parameter, ``run --prune`` and ``--salvage``."""

from __future__ import annotations

import csv
import io
import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Annotated

import click
import pytest
import typer
import yaml
from typer.main import get_command
from typer.testing import CliRunner

from ehbench import __version__, console, store
from ehbench.cli import app
from ehbench.cli.studies import WORKER_START_HELP_S
from ehbench.study import schedule

ROOT = Path(__file__).resolve().parents[1]
SPEC = """\
name: t
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.3 s, substeps: 10}
groups:
  ko:
    vary: {controller.k_o: [500, 750]}
"""
NOISE = re.compile(r"\{\w+\}|<(bool|int|str|float|path|list\[\w+\])>|\[x>=")


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args], env={"COLUMNS": "200"})


def _commands() -> dict[str, click.Command]:
    root = get_command(app)
    out = {}
    for name, cmd in root.commands.items():  # type: ignore[attr-defined]
        subs = getattr(cmd, "commands", None)
        out.update({f"{name} {k}": v for k, v in subs.items()} if subs else {name: cmd})
    return out


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> tuple[Path, Path, Path]:
    """(spec, A, B): the study run as is, and with the model's beta_e changed (every run id
    changes, every (study, label) stays)."""
    d = tmp_path_factory.mktemp("conv")
    spec = d / "t.yaml"
    spec.write_text(SPEC)
    a, b = d / "a.h5", d / "b.h5"
    for out, sets in ((a, []), (b, ["--set", "controller.model.beta_e=800 MPa"])):
        r = _invoke("run", spec, "-o", out, "-j", "1", "-q", *sets)
        assert r.exit_code == 0, r.output
    return spec, a, b


# --- help ---------------------------------------------------------------------------------


def test_version_and_short_help():
    assert _invoke("--version").stdout == f"ehbench {__version__}\n"
    assert _invoke("-h").stdout == _invoke("--help").stdout
    assert _invoke("run", "-h").stdout == _invoke("run", "--help").stdout
    top = _invoke("--help").stdout
    assert "--install-completion" in top and "--show-completion" in top


@pytest.mark.parametrize("name", list(_commands()))
def test_help_shows_defaults_without_type_noise(name):
    text = _invoke(*name.split(), "--help").stdout
    assert text.startswith("Usage: ")
    assert not NOISE.search(text), NOISE.search(text)
    cmd = _commands()[name]
    for p in cmd.params:
        shown = isinstance(p, click.Option) and not p.is_flag and p.default not in (None, "")
        if shown and not p.multiple:
            assert f"[default: {p.default}" in text, (name, p.name)


def test_noise_check_catches_typer_default_markup():
    """Negative control: a plain Typer command with rich markup shows the noise and eats a
    bracketed default."""
    demo = typer.Typer(rich_markup_mode="rich")

    @demo.command()
    def go(
        out: Annotated[Path | None, typer.Option("-o", help="Results file [results/x.h5].")] = None,
    ) -> None:
        """Go."""

    text = CliRunner().invoke(demo, ["--help"], env={"COLUMNS": "200"}).stdout
    assert NOISE.search(text) and "results/x.h5" not in text


def test_run_help_is_true_to_auto_jobs():
    assert WORKER_START_HELP_S == schedule.WORKER_START_S
    text = " ".join(_invoke("run", "--help").stdout.split())
    assert f"start-up ({schedule.WORKER_START_S:g} s)" in text and "on all cores;" not in text
    assert "[default: results/<spec name>.h5]" in text


def test_same_flags_for_the_same_meaning():
    short = {"--out": "-o", "--quiet": "-q", "--jobs": "-j"}
    seen = set()
    for name, cmd in _commands().items():
        for p in cmd.params:
            long = next((o for o in p.opts if o.startswith("--")), "")
            if long in short:
                assert short[long] in p.opts, (name, long)
                seen.add(long)
            if long == "--study":
                assert p.multiple, name
                seen.add(long)
    assert seen == {*short, "--study"}


def test_help_leaves_heavy_modules_unimported():
    heavy = ["numba", "h5py", "matplotlib", "pint", "ehbench.sim.simulate"]
    code = (
        "import sys\nfrom ehbench.cli import main\ntry:\n    main({argv})\n"
        "except SystemExit:\n    pass\n{extra}"
        f"print([m for m in {heavy!r} if m in sys.modules])"
    )

    def loaded(argv, extra=""):
        out = subprocess.run([sys.executable, "-c", code.format(argv=argv, extra=extra)],
                             capture_output=True, text=True, check=True, cwd=ROOT)  # fmt: skip
        return json.loads(out.stdout.strip().splitlines()[-1].replace("'", '"'))

    assert loaded(["--help"]) == []
    assert loaded(["run", "--help"]) == []
    control = loaded(["--help"], "import ehbench.sim.simulate\n")  # negative control
    assert "numba" in control and "ehbench.sim.simulate" in control


# --- tables -------------------------------------------------------------------------------


def test_metrics_table_fits_100_columns(results, monkeypatch, capsys):
    from rich.console import Console

    _, a, _ = results
    width = 100
    monkeypatch.setattr(console, "_console", lambda stderr=False: Console(
        width=width, force_terminal=True, color_system=None))  # fmt: skip
    console.print_metrics(a, "table")
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert max(map(len, lines)) <= width and "…" not in text
    for word in ("overshoot", "settling", "steady", "current", "travel", "k_o=500"):
        assert word in text, word  # whole words: wrapped at spaces, never folded or cut
    monkeypatch.setattr(console, "_console", lambda stderr=False: Console(
        width=60, force_terminal=True, color_system=None))  # fmt: skip
    console.print_metrics(a, "table")  # control: too narrow for the words, rich crops
    assert "overshoot" not in capsys.readouterr().out.replace("\n", "")


def test_without_a_tty_tables_are_tab_separated(results):
    _, a, _ = results
    lines = _invoke("metrics", a).stdout.splitlines()
    rows = [line.split("\t") for line in lines]
    assert rows[0][:4] == ["study", "case", "status", "verdict"] and len(rows) == 3
    assert {len(r) for r in rows} == {4 + 6}
    shown = _invoke("show", a).stdout
    assert "study\tcases\tok\tunstable\terror" in shown


def test_singular_counts_and_no_negative_zero(tmp_path):
    spec = tmp_path / "one.yaml"
    spec.write_text(
        SPEC.split("groups:")[0] + "groups:\n  ko:\n    vary: {controller.k_o: [500]}\n"
    )
    r = _invoke("validate", spec)
    assert r.exit_code == 0, r.output
    assert "t: 1 case in 1 study, 1 unique run" in r.stdout and "1 cases" not in r.stdout
    assert console.num(-0.0) == "0" and console.num(-0.00001) == "-1e-05"
    assert console.num(math.nan) == "-" and console.plural(2, "case") == "2 cases"


# --- show --config, simulate --dry-run ------------------------------------------------------


def test_show_config_prints_the_resolved_case(results):
    _, a, _ = results
    run_id = store.read_table(a)[0].run_id
    r = _invoke("show", a, "--config", run_id)
    assert r.exit_code == 0, r.output
    assert yaml.safe_load(r.stdout) == store.read_case(a, run_id)
    r = _invoke("show", a, "--config", "0123456789abcdef")  # control: an unknown run
    assert r.exit_code == 2 and r.stderr.startswith("ehbench: error: run 0123456789abcdef")


def test_simulate_dry_run_runs_nothing(results, monkeypatch):
    from ehbench.sim import evaluate
    from ehbench.study.spec import load_spec

    spec, _, _ = results

    def boom(case):
        raise AssertionError("simulated")

    monkeypatch.setattr(evaluate, "evaluate", boom)
    r = _invoke("simulate", spec, "--dry-run", "--set", "controller.k_o=900")
    assert r.exit_code == 0, r.output
    case = load_spec(spec, ["controller.k_o=900"]).base
    assert yaml.safe_load(r.stdout) == json.loads(json.dumps(case.to_dict()))
    assert case.run_id() in r.stdout.splitlines()[0]
    assert _invoke("simulate", spec).exit_code != 0  # control: without --dry-run it runs


# --- diff ---------------------------------------------------------------------------------


def test_diff_matches_by_label_and_reports_changes(results):
    _, a, b = results
    r = _invoke("diff", a, b, "--json")
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)
    ra = {x.label: x for x in store.read_table(a)}
    rb = {x.label: x for x in store.read_table(b)}
    changed = [x for x in rows if x["metric"] == "peak_current_mA"]
    assert {x["label"] for x in changed} == set(ra) == set(rb)
    for x in changed:
        va, vb = (
            ra[x["label"]].metrics["peak_current_mA"],
            rb[x["label"]].metrics["peak_current_mA"],
        )
        assert (x["a"], x["b"]) == (va, vb) and x["diff"] == vb - va
        assert x["rel_diff"] == pytest.approx((vb - va) / abs(va), rel=1e-12)
    assert sum(x["note"].startswith("case changed") for x in rows) == len(ra)
    same = _invoke("diff", a, a)  # negative control: a file against itself
    assert same.exit_code == 0 and "no metric changed" in same.stdout
    assert json.loads(_invoke("diff", a, a, "--json").stdout) == []
    everything = json.loads(_invoke("diff", a, a, "--json", "--all").stdout)
    assert everything and all(x["diff"] in (0.0, None) for x in everything)


def test_diff_formats(results):
    _, a, b = results
    table = list(csv.reader(io.StringIO(_invoke("diff", a, b, "--csv").stdout)))
    assert table[0] == ["study", "label", "run_id", "metric", "a", "b", "diff", "rel_diff", "note"]
    md = _invoke("diff", a, b, "--md").stdout
    assert md.startswith("| study | label | metric | A | B | B - A | rel |")
    tsv = _invoke("diff", a, b).stdout.splitlines()
    assert tsv[1].split("\t")[:3] == ["study", "label", "metric"]
    r = _invoke("diff", a, b, "--md", "--json")
    assert r.exit_code == 2 and "--md and --json: choose one output format" in r.stderr


# --- tidy data ----------------------------------------------------------------------------


def test_metrics_csv_has_the_columns_of_to_frame(results):
    pytest.importorskip("pandas")
    _, a, _ = results
    rows = list(csv.DictReader(io.StringIO(_invoke("metrics", a, "--csv").stdout)))
    frame = store.to_frame(a)
    assert set(rows[0]) == set(frame.columns)
    assert list(rows[0])[:6] == ["study", "label", "run_id", "controller", "status", "verdict"]
    assert [k for k in rows[0] if k not in console.FIRST] == [
        k for k in frame.columns if k not in console.FIRST
    ]
    for row, (_, want) in zip(rows, frame.iterrows(), strict=True):
        assert row["controller.k_o_1_per_s"] != ""  # every parameter, not only the varied
        assert float(row["controller.k_o_1_per_s"]) == want["controller.k_o_1_per_s"]
        assert float(row["rig.actuator.beta_e_Pa"]) == want["rig.actuator.beta_e_Pa"]


def _recipes() -> list[str]:
    text = (ROOT / "docs" / "cli.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_docs_recipes_run(results):
    pytest.importorskip("pandas")
    _, a, _ = results
    recipes = _recipes()
    assert len(recipes) == 2
    pandas_ns: dict = {"RESULTS": str(a)}
    exec(recipes[0], pandas_ns)
    assert len(pandas_ns["df"]) == 2 and list(pandas_ns["by_gain"].index) == [500.0, 750.0]
    h5_ns: dict = {"RESULTS": str(a)}
    exec(recipes[1], h5_ns)
    assert isinstance(h5_ns["status"], str) and "peak_current_mA" in h5_ns["metrics"]


# --- run --prune, --salvage (the library side: RunOptions.prune, store.salvage) -------------


def test_run_prune_reaches_the_options(results, monkeypatch, tmp_path):
    spec, _, _ = results
    seen = {}

    def fake_run(loaded, target, opts, progress):
        seen["opts"] = opts
        raise KeyboardInterrupt

    monkeypatch.setattr("ehbench.study.runner.run_study", fake_run)
    r = _invoke("run", spec, "-o", tmp_path / "p.h5", "--prune")
    assert r.exit_code == 130 and seen["opts"].prune is True
    _invoke("run", spec, "-o", tmp_path / "p.h5")
    assert seen["opts"].prune is False


@pytest.mark.parametrize("command", ["show", "metrics"])
def test_salvage_copies_the_readable_runs(results, tmp_path, command):
    """--salvage OUT: store.salvage copies every readable run into a new file and says so."""
    _, a, _ = results
    out = tmp_path / "s.h5"
    r = _invoke(command, a, "--salvage", out)
    assert r.exit_code == 0, r.output
    assert out.is_file() and str(out) in r.stdout
    assert [x.run_id for x in store.read_table(out)] == [x.run_id for x in store.read_table(a)]
