"""A run on workers dispatches its first tasks before the expansion of its cases ends
(ehbench.study.runner._run_early) and makes the same file as a run that expands first: the
same listing (spec order, a case listed twice run once), counts and bitwise metrics as -j 1;
a case refused late in the expansion raises the error it always did with nothing written;
a resume (runs to reuse) or a journal to recover expands first, as before."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from ehbench.core.strict import SpecError
from ehbench.store import Journal, read_table
from ehbench.study import runner
from ehbench.study.runner import RunOptions, run_study
from ehbench.study.spec import load_spec

KO = list(range(300, 1100, 20))  # 40 cases
SPEC = f"""\
name: early
rig: {{preset: paper}}
controller: {{kind: nlc, k_o: 750 1/s}}
reference: {{kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.02 s, t_off: 0.06 s, T: 0.01 s}}
sim: {{Ts: 1 ms, duration: 0.08 s}}
groups:
  ko:
    vary: {{controller.k_o: {KO}}}
  again:
    vary: {{controller.k_o: [500]}}
"""


def _spec(tmp_path: Path, text: str = SPEC):
    path = tmp_path / "early.yaml"
    path.write_text(text)
    return load_spec(path)


@pytest.fixture
def first_task(monkeypatch) -> list[tuple[int, bool]]:
    """(cases expanded, expansion ended) when each run drew its first task."""
    seen: list[tuple[int, bool]] = []
    real = runner._Feed.chunks

    def chunks(self, *args):
        gen = real(self, *args)
        first = next(gen, None)
        if first is None:
            return
        seen.append((len(self.listed), self.exhausted))
        yield first
        yield from gen

    monkeypatch.setattr(runner._Feed, "chunks", chunks)
    return seen


def _table(out: Path) -> list[tuple]:
    return [(r.study, r.position, r.label, r.run_id, r.status) for r in read_table(out)]


def _metrics(out: Path) -> dict[str, np.ndarray]:
    return {r.run_id: np.array(list(r.metrics.values())) for r in read_table(out)}


def test_an_early_run_makes_the_file_of_a_serial_one(tmp_path, first_task):
    spec = _spec(tmp_path)
    a, b = tmp_path / "j1.h5", tmp_path / "j2.h5"
    sa = run_study(spec, a, RunOptions(n_jobs=1))
    assert first_task == []  # -j 1 expands first (the in-process path)
    sb = run_study(spec, b, RunOptions(n_jobs=2))
    assert len(first_task) == 1 and first_task[0][0] < 41 and not first_task[0][1]
    for s in (sa, sb):
        assert (s.n_listed, s.n_unique, s.n_skipped, s.n_run, s.n_stored) == (41, 40, 0, 40, 40)
        assert s.counts == sa.counts and s.verdicts == sa.verdicts
    assert sb.n_jobs == 2 and sb.chunk_size == 6  # ceil(41 / (4 tasks x 2 workers))
    assert _table(a) == _table(b)  # spec order; the duplicate listed, run once
    ma, mb = _metrics(a), _metrics(b)
    assert ma.keys() == mb.keys() and len(ma) == 40
    assert all(np.array_equal(ma[k], mb[k], equal_nan=True) for k in ma)
    # a resume with nothing to do: no task at all; with runs to reuse: expanded first
    assert run_study(spec, b, RunOptions(n_jobs=2)).n_run == 0 and len(first_task) == 1


def test_a_resume_expands_first(tmp_path, first_task):
    spec = _spec(tmp_path)
    out = tmp_path / "r.h5"
    short = _spec(tmp_path, SPEC.replace(str(KO), str(KO[:30])))
    run_study(short, out, RunOptions(n_jobs=1))
    s = run_study(spec, out, RunOptions(n_jobs=2))
    assert (s.n_run, s.n_skipped) == (10, 30)
    assert first_task == []  # not the early path: the whole expansion first, as before


def test_a_case_refused_late_raises_its_error_and_writes_nothing(tmp_path, first_task):
    bad = SPEC.replace("  again:\n    vary: {controller.k_o: [500]}", "  bad:\n    vary: "
                       "{controller.model.beta_e: [-1]}")  # fmt: skip
    spec = _spec(tmp_path, bad)
    messages = []
    for j in (1, 2):
        out = tmp_path / f"bad{j}.h5"
        with pytest.raises(SpecError) as exc:
            run_study(spec, out, RunOptions(n_jobs=j))
        messages.append(str(exc.value))
        assert not out.exists() and not Journal.path_for(out).exists()
    assert messages[0] == messages[1] and "groups.bad.vary.controller.model.beta_e" in messages[0]
    assert len(first_task) == 1 and not first_task[0][1]  # -j 2 had dispatched already


def test_ctrl_c_before_the_plan_leaves_nothing(tmp_path, monkeypatch, first_task):
    def interrupted(self, check=None, every=1000):
        time.sleep(0.3)  # the workers on their first tasks (a Ctrl-C in the first
        raise KeyboardInterrupt  # milliseconds can trip a race inside loky's shutdown)

    monkeypatch.setattr(runner._Feed, "finish", interrupted)
    out = tmp_path / "c.h5"
    with pytest.raises(KeyboardInterrupt):
        run_study(_spec(tmp_path), out, RunOptions(n_jobs=2))
    assert first_task and not out.exists() and not Journal.path_for(out).exists()
