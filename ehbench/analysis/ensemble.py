"""Ensemble metrics of the seeded runs of a noise block (``docs/metrics.md``, "Sensor noise").

A *family* is the runs of one case over the seeds of its group's ``noise`` block
(:mod:`ehbench.study.noise`): same study, same varied values but ``sim.seed``. Of each
family, from the stored traces of its seeds:

- the **ensemble mean**: the step metrics (``ehbench.sim.metrics.run_metrics``, every key of
  ``ALL_METRIC_KEYS``) and the closed-loop verdict of the sample-by-sample mean over the
  seeds of the true force F, the applied current i and the piston position x_p, as an
  experimenter averages repeated trials: the deterministic response with the noise reduced
  by sqrt(N);
- the **jitter**: the noise-driven part of the force, F of a seed minus the ensemble mean,
  over the steady window of each step (the last min(20 %, 0.1 s) of its window, as the
  metrics and the verdict take it): ``jitter_rms_N`` the rms over all seeds and samples,
  times sqrt(N / (N - 1)) (the mean holds 1/N of each seed's noise), ``jitter_p2p_N`` the
  median over the seeds of the peak to peak; ``_down`` for the removal's window;
- the **spread**: each stored per-seed metric's min, median and max over the seeds.

The ensemble is computed on reading, never stored: the results file keeps the N runs (their
traces must be stored in full, ``--traces full``, the default). A family with a run that is
not ``ok`` (or without full traces) has an ensemble record of that status with NaN metrics.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ehbench.analysis.case import reference_events
from ehbench.sim.metrics import ALL_METRIC_KEYS, run_metrics
from ehbench.sim.trajectory import CHANNELS, Trajectory
from ehbench.sim.verdict import event_parts, run_verdict
from ehbench.store import RunRecord
from ehbench.study.noise import SEED_KEY, family_label

JITTER_KEYS = ("jitter_rms_N", "jitter_p2p_N", "jitter_rms_N_down", "jitter_p2p_N_down")
MEAN_CHANNELS = ("F", "i", "x_p")  #: channels averaged over the seeds; F_d is the same in all


@dataclass(frozen=True)
class Family:
    """The seeded runs of one case: its study, family label, varied values without the seed,
    and the per-seed records in seed order."""

    study: str
    label: str
    params: tuple[tuple[str, Any], ...]
    runs: tuple[RunRecord, ...]

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(int(r.params[SEED_KEY]) for r in self.runs)


@dataclass(frozen=True)
class Ensemble:
    """What a family's seeds give together: the ensemble-mean record (its metrics and the
    jitter keys), and the spread of every per-seed metric as (min, median, max)."""

    family: Family
    record: RunRecord
    jitter: dict[str, float]
    spread: dict[str, tuple[float, float, float]] = field(default_factory=dict)


def is_seeded(rec: RunRecord) -> bool:
    """Whether a run is one seed of a noise block (its varied values hold ``sim.seed``)."""
    return SEED_KEY in rec.params


def families(records: Sequence[RunRecord]) -> list[Family]:
    """The families of the seeded records, in order of first appearance."""
    out: dict[tuple[str, str], list[RunRecord]] = {}
    for r in records:
        if is_seeded(r):
            out.setdefault((r.study, family_label(r.label)), []).append(r)
    fams = []
    for (study, label), runs in out.items():
        runs.sort(key=lambda r: r.params[SEED_KEY])
        params = tuple((k, v) for k, v in runs[0].params.items() if k != SEED_KEY)
        fams.append(Family(study, label, params, tuple(runs)))
    return fams


def _strip_seed(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k != SEED_KEY}


def _spread(runs: Sequence[RunRecord]) -> dict[str, tuple[float, float, float]]:
    out = {}
    for k in ALL_METRIC_KEYS:
        v = np.array([r.metrics.get(k, math.nan) for r in runs], dtype=float)
        v = v[np.isfinite(v)]
        nan3 = (math.nan, math.nan, math.nan)
        out[k] = (float(v.min()), float(np.median(v)), float(v.max())) if v.size else nan3
    return out


class _Rig:
    """The part of a Case that :func:`ehbench.sim.verdict.run_verdict` reads (i_rated)."""

    def __init__(self, case: Mapping[str, Any]) -> None:
        valve = type("Valve", (), {"i_rated": float(case["rig"]["valve"]["i_rated"])})
        self.rig = type("Rig", (), {"valve": valve})


def _jitter(t: np.ndarray, F: np.ndarray, mean: np.ndarray, events: tuple, t_end: float) -> dict:
    n = F.shape[0]
    out = dict.fromkeys(JITTER_KEYS, math.nan)
    for label, suffix in (("apply", ""), ("remove", "_down")):
        event = next((e for e in events if e.label == label), None)
        parts = event_parts(t, event, t_end) if event is not None else None
        if parts is None or n < 2:
            continue
        d = F[:, parts[1]] - mean[parts[1]]
        out["jitter_rms_N" + suffix] = float(np.sqrt(np.mean(d**2) * n / (n - 1)))
        out["jitter_p2p_N" + suffix] = float(np.median(np.ptp(d, axis=1)))
    return out


def ensemble(
    fam: Family,
    trajectory: Callable[[str], Mapping[str, np.ndarray]],
    case: Callable[[str], Mapping[str, Any]],
    info: Callable[[str], Mapping[str, Any]],
) -> Ensemble:
    """The ensemble of a family; ``trajectory``, ``case`` and ``info`` read a run's stored
    traces, case dict and info (``ehbench.store.read_trajectory``, ``read_case``,
    ``read_run``) by run id."""
    first = fam.runs[0]
    rid = f"{first.run_id}~{len(fam.runs)}"  # not a stored run: the family's ensemble
    base = dict(run_id=rid, study=fam.study, position=first.position // max(len(fam.runs), 1),
                label=fam.label, controller=first.controller, params=_strip_seed(first.params),
                given=_strip_seed(first.given))  # fmt: skip
    spread = _spread(fam.runs)
    bad = next((r for r in fam.runs if r.status != "ok"), None)
    nan = dict.fromkeys(ALL_METRIC_KEYS, math.nan)
    if bad is not None:
        rec = RunRecord(**base, status=bad.status, message=f"seed {bad.params[SEED_KEY]}: "
                        f"{bad.status}", metrics=nan, verdict=bad.verdict)  # fmt: skip
        return Ensemble(fam, rec, dict.fromkeys(JITTER_KEYS, math.nan), spread)
    try:
        trajs = [trajectory(r.run_id) for r in fam.runs]
        step = {int(info(r.run_id)["traces"]["step"]) for r in fam.runs}
    except Exception as exc:  # noqa: BLE001 - no traces: the ensemble cannot be formed
        rec = RunRecord(**base, status="no_traces", message=str(exc), metrics=nan)
        return Ensemble(fam, rec, dict.fromkeys(JITTER_KEYS, math.nan), spread)
    if step != {1} or any(not all(c in tr for c in (*MEAN_CHANNELS, "F_d")) for tr in trajs):
        msg = "the ensemble needs full traces of F, F_d, i, x_p (--traces full)"
        rec = RunRecord(**base, status="no_traces", message=msg, metrics=nan)
        return Ensemble(fam, rec, dict.fromkeys(JITTER_KEYS, math.nan), spread)
    n = min(tr["t"].size for tr in trajs)
    t = trajs[0]["t"][:n]
    stacked = {c: np.stack([tr[c][:n] for tr in trajs]) for c in MEAN_CHANNELS}
    mean = {c: stacked[c].mean(axis=0) for c in MEAN_CHANNELS}
    c0 = case(first.run_id)
    events = reference_events(c0)
    n_planned = int(info(first.run_id)["n_planned"])
    Ts = float(t[1] - t[0]) if t.size > 1 else 0.0
    t_end = float(t[0]) + (n_planned - 1) * Ts
    metrics = run_metrics(t, mean["F"], trajs[0]["F_d"][:n], mean["i"], mean["x_p"], events,
                          t_end=t_end)  # fmt: skip
    data = np.full((n, len(CHANNELS)), np.nan)
    data[:, CHANNELS.index("t")] = t
    data[:, CHANNELS.index("F_d")] = trajs[0]["F_d"][:n]
    for c in MEAN_CHANNELS:
        data[:, CHANNELS.index(c)] = mean[c]
    verdict = run_verdict(Trajectory(data, "ok", n_planned, events), _Rig(c0))  # type: ignore[arg-type]
    jitter = _jitter(t, stacked["F"], mean["F"], events, t_end)
    rec = RunRecord(**base, status="ok", message="", metrics={**metrics, **jitter},
                    verdict=verdict)  # fmt: skip
    return Ensemble(fam, rec, jitter, spread)


def ensembles(records: Sequence[RunRecord], source: Any) -> list[Ensemble]:
    """The ensemble of every family of seeded runs in ``records``, read from ``source`` (a
    results file path or an open h5py File)."""
    from ehbench import store

    done: dict[tuple[str, ...], Ensemble] = {}  # a family listed in two groups is read once
    out = []
    for fam in families(records):
        ids = tuple(r.run_id for r in fam.runs)
        if ids not in done:
            done[ids] = ensemble(
                fam,
                lambda rid: store.read_trajectory(source, rid),
                lambda rid: store.read_case(source, rid),
                lambda rid: store.read_run(source, rid),
            )
        e = done[ids]
        first = fam.runs[0]
        rec = replace(e.record, study=fam.study, label=fam.label,
                      position=first.position // len(fam.runs), params=_strip_seed(first.params),
                      given=_strip_seed(first.given))  # fmt: skip
        out.append(replace(e, family=fam, record=rec))
    return out
