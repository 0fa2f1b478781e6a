"""A study too big for the parent's memory is refused at once, before anything is drawn,
built or written: 1e8 Monte Carlo cases with the case limit raised name the count, the
memory it would need and the machine's; a study that fits is not refused (the control)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.core.strict import SpecError
from ehbench.study import groups
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
MC = """
groups:
  mc:
    kind: monte_carlo
    n: {n}
    seed: 1
    sample:
      rig.actuator.beta_e: {{dist: normal, mean: 850 MPa, sd: 60 MPa}}
"""


def _spec(tmp_path: Path, n: int) -> Path:
    base = (ROOT / "experiments" / "nominal.yaml").read_text().split("groups:")[0]
    path = tmp_path / "big.yaml"
    path.write_text(base + MC.format(n=n))
    return path


def test_1e8_cases_are_refused_at_once_naming_the_memory(tmp_path):
    path = _spec(tmp_path, 10**8)
    out = tmp_path / "big.h5"
    t0 = time.perf_counter()
    res = CliRunner().invoke(app, ["run", str(path), "-o", str(out), "--max-cases", "200000000"])
    assert time.perf_counter() - t0 < 10.0  # nothing drawn: 1e8 samples would take longer
    assert res.exit_code == 2, res.output
    (line,) = res.stderr.splitlines()
    assert line.startswith("ehbench: error: groups: expand to 100000000 cases; a run keeps "
                           "about 8 kB per listed case in memory, 800 GB in all, more than "
                           "half of this machine's ")  # fmt: skip
    assert "split the study" in line and "Traceback" not in res.output
    assert not out.exists() and list(tmp_path.iterdir()) == [path]


def test_the_memory_guard_is_the_machines(tmp_path, monkeypatch):
    spec = load_spec(_spec(tmp_path, 1000))
    assert groups.check_size(spec) == 1000  # fits: not refused
    monkeypatch.setattr(groups, "physical_memory", lambda: 10 * groups.PARENT_BYTES_PER_CASE)
    with pytest.raises(SpecError, match=r"^groups: expand to 1000 cases; .* of this machine's"):
        groups.check_size(spec)
    monkeypatch.setattr(groups, "physical_memory", lambda: 0)  # unknown: no guess, no refusal
    assert groups.check_size(spec) == 1000
