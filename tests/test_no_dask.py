"""The loky-only install: ``--backend dask`` without dask.distributed is a one-line error with
exit status 2 and nothing written. Runs whether or not dask is installed (the missing module is
simulated through ``sys.modules``), unlike tests/test_backends.py, which needs a cluster."""

from __future__ import annotations

import sys
import types

import pytest
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.study.backends import BackendError, check

SPEC = """\
name: b
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.15 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.2 s}
"""


def test_dask_not_installed_is_one_line_and_exit_2(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import raises ImportError
    with pytest.raises(BackendError, match=r"dask\.distributed is not installed"):
        check("dask")
    path = tmp_path / "b.yaml"
    path.write_text(SPEC)
    res = CliRunner().invoke(
        app, ["run", str(path), "-o", str(tmp_path / "b.h5"), "--backend", "dask"]
    )
    assert res.exit_code == 2, res.output
    assert res.stderr.splitlines() == [
        "ehbench: error: --backend dask: dask.distributed is not installed "
        "(pip install 'ehbench[dask]')"
    ]
    assert not (tmp_path / "b.h5").exists()


def test_the_check_follows_the_import(monkeypatch):
    """The negative control: with an importable (stand-in) dask.distributed the same check
    passes, so the error above comes from the missing module, not from the option."""
    dask = types.ModuleType("dask")
    dist = types.ModuleType("dask.distributed")
    dask.distributed = dist  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "dask", dask)
    monkeypatch.setitem(sys.modules, "dask.distributed", dist)
    check("dask")
    check("loky")
