"""A study too big for the parent's memory is refused at once, before anything is drawn,
built or written: 1e8 Monte Carlo cases with the case limit raised name the count, the
memory it would need and the machine's; a study that fits is not refused (the control)."""

from __future__ import annotations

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


def test_1e8_cases_are_refused_at_once_naming_the_memory(tmp_path, monkeypatch):
    from ehbench.study import sampling

    path = _spec(tmp_path, 10**8)
    out = tmp_path / "big.h5"
    drawn: list[int] = []  # refused before any sample is drawn (a count, not a timing)
    for name in ("monte_carlo_column", "monte_carlo_matrix", "sensitivity_matrix"):
        real = getattr(sampling, name)
        monkeypatch.setattr(sampling, name, lambda *a, _r=real, **k: drawn.append(1) or _r(*a, **k))
    res = CliRunner().invoke(app, ["run", str(path), "-o", str(out), "--max-cases", "200000000"])
    assert drawn == []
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


def test_the_draw_counter_sees_a_draw(tmp_path, monkeypatch):
    """Negative control of the test above: a spec of 20 cases does draw its design."""
    from ehbench.study import sampling

    path = _spec(tmp_path, 20)
    drawn: list[int] = []
    for name in ("monte_carlo_column", "monte_carlo_matrix", "sensitivity_matrix"):
        real = getattr(sampling, name)
        monkeypatch.setattr(sampling, name, lambda *a, _r=real, **k: drawn.append(1) or _r(*a, **k))
    res = CliRunner().invoke(app, ["validate", str(path)])
    assert res.exit_code == 0, res.output
    assert drawn
