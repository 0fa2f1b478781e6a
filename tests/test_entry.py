"""The ``ehbench`` script (ehbench.__main__): it reads from the arguments whether they ask
for a ``run`` on loky workers and then starts the workers' fork server before the command
line is imported. The reading is checked against click's own parse of the same arguments
(the condition of ``ehbench.cli.studies.run``: backend loky and ``-j`` not 1). When the
command ends, its objects are frozen out of the garbage collector (a quick exit)."""

from __future__ import annotations

import gc
import multiprocessing
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import typer

from ehbench.__main__ import wants_workers
from ehbench.cli import app

ROOT = Path(__file__).resolve().parents[1]

#: arguments after ``ehbench`` that click parses (the spec need not exist: nothing runs)
PLAIN = [
    ["run", "s.yaml"],
    ["run", "s.yaml", "-j", "1"],
    ["run", "s.yaml", "-j1"],
    ["run", "s.yaml", "--jobs=1"],
    ["run", "s.yaml", "--jobs", "1"],
    ["run", "s.yaml", "-j", "2"],
    ["run", "s.yaml", "-j2"],
    ["run", "s.yaml", "--jobs=2"],
    ["run", "s.yaml", "-j", "-1"],
    ["run", "s.yaml", "-j", "0"],
    ["run", "-j", "1", "s.yaml"],
    ["run", "s.yaml", "-j", "2", "-j", "1"],  # the last one wins
    ["run", "s.yaml", "-j", "1", "--jobs", "2"],
    ["run", "s.yaml", "--backend", "dask"],
    ["run", "s.yaml", "--backend=dask", "-j", "2"],
    ["run", "s.yaml", "--backend", "loky", "-j2"],
    ["run", "s.yaml", "--backend", "dask", "--backend", "loky"],
    ["run", "s.yaml", "-q", "--force", "-o", "out.h5", "-j", "2"],
    ["run", "s.yaml", "--set", "controller.k_o=700 1/s", "-j", "1"],
    ["run", "s.yaml", "--traces", "none", "--chunk", "5"],
]


def _click_says(args: list[str]) -> bool:
    """What ``ehbench.cli.studies.run`` decides for ``ehbench <args>``, from click's parse."""
    group = typer.main.get_command(app)
    ctx = group.commands["run"].make_context("run", list(args[1:]), resilient_parsing=True)
    return ctx.params["backend"] == "loky" and ctx.params["jobs"] != 1


@pytest.mark.parametrize("args", PLAIN, ids=" ".join)
def test_the_reading_agrees_with_click(args):
    assert wants_workers(args) == _click_says(args)


def test_the_table_has_both_answers():
    """The comparison above means something: the table holds runs of each kind."""
    assert {_click_says(a) for a in PLAIN} == {True, False}


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["validate", "s.yaml", "-j", "2"],
        ["simulate", "s.yaml"],
        ["--version"],
        ["run", "--help"],
        ["run", "s.yaml", "-h"],
        ["run", "s.yaml", "-j", "two"],
        ["run", "s.yaml", "-j"],
        ["run", "s.yaml", "--", "-j", "2"],
    ],
    ids=" ".join,
)
def test_anything_else_is_left_to_the_command(args):
    assert not wants_workers(args)


def test_the_script_is_this_entry_point():
    text = (ROOT / "pyproject.toml").read_text()
    scripts = text.split("[project.scripts]", 1)[1].split("\n[", 1)[0]
    assert re.findall(r'^ehbench\s*=\s*"([^"]+)"', scripts, re.M) == ["ehbench.__main__:main"]


PROBE = """
import importlib.abc, importlib.util, sys
seen = {}

class Fake(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    # ehbench.cli replaced by a module that does nothing: what the process holds is
    # recorded at the moment the command line is imported
    def find_spec(self, name, path, target=None):
        if name != "ehbench.cli":
            return None
        from multiprocessing import forkserver
        seen["typer"] = "typer" in sys.modules
        seen["server"] = forkserver._forkserver._forkserver_pid is not None
        return importlib.util.spec_from_loader(name, self)
    def create_module(self, spec):
        return None
    def exec_module(self, module):
        module.main = lambda: 0

sys.meta_path.insert(0, Fake())
sys.argv = ["ehbench", *sys.argv[1:]]
from ehbench.__main__ import main
main()
print(seen["typer"], seen["server"])
"""


@pytest.mark.skipif(
    not sys.platform.startswith("linux")
    or "forkserver" not in multiprocessing.get_all_start_methods(),
    reason="the fork server is used on Linux",
)
@pytest.mark.parametrize(("jobs", "started"), [("2", True), ("1", False)])
def test_the_server_starts_before_the_command_line(jobs, started):
    """In a fresh process: when the command line is imported, the server is running for
    ``-j 2`` (and typer is not imported yet), not for ``-j 1``."""
    env = {k: v for k, v in os.environ.items() if k != "EHBENCH_WORKER_START"}
    out = subprocess.run(
        [sys.executable, "-c", PROBE, "run", "s.yaml", "-j", jobs],
        capture_output=True, text=True, timeout=120, env=env, check=True,
    )  # fmt: skip
    assert out.stdout.split() == ["False", str(started)]


@pytest.mark.parametrize("ending", ["returns", "exits", "raises"])
def test_the_objects_are_frozen_out_of_the_collector_when_the_command_ends(ending, monkeypatch):
    """However the command ends (a return, SystemExit as click's standalone mode ends, an
    error), its objects are frozen before the interpreter shuts down, and the ending
    itself passes through unchanged."""
    import ehbench.cli
    from ehbench import __main__ as entry

    def command() -> int:
        assert gc.get_freeze_count() == 0  # nothing frozen before the command has ended
        if ending == "exits":
            raise SystemExit(3)
        if ending == "raises":
            raise RuntimeError("boom")
        return 7

    monkeypatch.setattr(ehbench.cli, "main", command)
    monkeypatch.setattr(sys, "argv", ["ehbench", "validate", "s.yaml"])
    gc.unfreeze()
    assert gc.get_freeze_count() == 0
    try:
        if ending == "exits":
            with pytest.raises(SystemExit) as exc:
                entry.main()
            assert exc.value.code == 3
        elif ending == "raises":
            with pytest.raises(RuntimeError, match="boom"):
                entry.main()
        else:
            assert entry.main() == 7
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()
