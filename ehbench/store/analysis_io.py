"""The ``/analysis`` groups of a results file, as plain HDF5 content (the analysis layer,
:mod:`ehbench.analysis.gsa`, gives them their meaning).

``/analysis/<study>`` holds attributes and one sub-group per metric, each with attributes
and float64 datasets. Writing edits a copy of the file beside it and puts it in place by the
store's one rule (:func:`ehbench.store.atomic.replace_atomically`); the caller holds the
output's lock."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ehbench.store.atomic import replace_atomically
from ehbench.store.layout import ANALYSIS_GROUP, LIBVER, beside


@dataclass(frozen=True)
class MetricGroup:
    """``/analysis/<study>/<name>``: attributes and float64 arrays."""

    name: str
    attrs: dict[str, Any]
    arrays: dict[str, np.ndarray]


@dataclass(frozen=True)
class AnalysisGroup:
    """``/analysis/<study>``: attributes and its metric groups (in writing order)."""

    study: str
    attrs: dict[str, Any]
    metrics: tuple[MetricGroup, ...]


def _write_group(f: h5py.File, a: AnalysisGroup) -> None:
    root = f.require_group(ANALYSIS_GROUP)
    if a.study in root:
        del root[a.study]
    g = root.create_group(a.study, track_order=True)
    g.attrs.update(a.attrs)
    for mg in a.metrics:
        m = g.create_group(mg.name)
        m.attrs.update(mg.attrs)
        for name, arr in mg.arrays.items():
            m.create_dataset(name, data=np.asarray(arr, dtype=np.float64), track_times=False)


def write_analyses(out: Path, groups: Sequence[AnalysisGroup]) -> None:
    """Put each ``/analysis/<study>`` of ``groups`` into the results file, atomically."""
    out = Path(out)
    with replace_atomically(out, beside(out, ".analysis.tmp", hidden=True), copy=True) as tmp:
        with h5py.File(tmp, "r+", libver=LIBVER) as f:
            for a in groups:
                _write_group(f, a)


def _read_metric(m: h5py.Group) -> MetricGroup:
    arrays = {name: np.asarray(m[name][()], dtype=float) for name in m}
    return MetricGroup(m.name.rsplit("/", 1)[-1], dict(m.attrs), arrays)


def read_analyses(f: h5py.File) -> dict[str, AnalysisGroup]:
    """Every ``/analysis/<study>`` of an open results file, by study (none: {})."""
    if ANALYSIS_GROUP not in f:
        return {}
    out = {}
    for study, g in f[ANALYSIS_GROUP].items():
        metrics = tuple(_read_metric(m) for m in g.values())
        out[study] = AnalysisGroup(study, dict(g.attrs), metrics)
    return out
