"""The ``/frequency_response`` group of a results file: the measured frequency response of
the ``frequency_response`` studies and their bandwidths (:mod:`ehbench.analysis.frequency`
gives them their meaning).

One attribute ``payload`` holds a JSON document (points, curves, cross-checks). Writing
replaces the group in a copy of the file and puts it in place by the store's one rule
(:func:`ehbench.store.atomic.replace_atomically`); the runs of the file are untouched. The
caller holds the output's lock (:func:`ehbench.store.lock.lock`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import h5py

from ehbench.store.atomic import replace_atomically
from ehbench.store.layout import LIBVER, beside
from ehbench.store.read import opened

FREQUENCY_GROUP = "frequency_response"


def plain(x: Any) -> Any:
    """NaN and inf as None (JSON has neither)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    return x


def write_frequency(out: Path, payload: dict[str, Any]) -> None:
    """Put ``/frequency_response`` (attribute ``payload``, JSON) into the file, atomically."""
    out = Path(out)
    with replace_atomically(out, beside(out, ".frequency.tmp", hidden=True), copy=True) as tmp:
        with h5py.File(tmp, "r+", libver=LIBVER) as f:
            if FREQUENCY_GROUP in f:
                del f[FREQUENCY_GROUP]
            g = f.create_group(FREQUENCY_GROUP)
            g.attrs["payload"] = json.dumps(plain(payload), allow_nan=False)


def read_frequency(source: str | Path | h5py.File) -> dict[str, Any] | None:
    """The stored payload, or None if the file has no ``/frequency_response``."""
    with opened(source) as f:
        if FREQUENCY_GROUP not in f:
            return None
        return json.loads(f[FREQUENCY_GROUP].attrs["payload"])
