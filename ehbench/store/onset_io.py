"""The ``/onset`` group of a results file: the onset gain of each claim set (docs/onset.md).

``/onset/<group>`` (``ko``, ``ko_alt``) holds one :class:`OnsetResult` as attributes, its
set suffix among them. Writing replaces the whole ``/onset`` group in a copy of the file
and puts it in place by the store's one rule (:func:`ehbench.store.atomic.replace_atomically`);
the runs of the file are untouched. The caller holds the output's lock
(:func:`ehbench.store.lock.lock`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import h5py

from ehbench.store.atomic import replace_atomically
from ehbench.store.layout import LIBVER, as_str, beside, check_suffix
from ehbench.store.read import opened

ONSET_GROUP = "onset"
NAN = float("nan")
#: How the output names each claim set (suffix -> words); others print as "set <suffix>".
SET_TITLES = {"": "nominal reference", "_alt": "second reference"}


@dataclass(frozen=True)
class OnsetResult:
    """The onset gain of one claim set and the runs at the ends of its bracket.

    k_onset = inf: no onset below the search limit; k_lo = 0: none found clean.
    """

    k_onset: float  #: geometric midpoint of the final bracket [1/s]
    k_lo: float  #: largest gain found clean [1/s]
    k_hi: float  #: smallest gain found meeting the criterion [1/s]
    criterion: str  #: the criterion, in words
    n_runs: int  #: simulations the search took
    suffix: str = ""  #: claim-set suffix ("" nominal reference, "_alt" second)
    group: str = "ko"  #: the ko group the template came from
    k_start: float = 750.0  #: where the search started [1/s]
    downward: bool = False  #: k_start met the criterion: the search went down
    note: str = ""  #: what was unusual, or ""
    template_run_id: str = ""  #: run id of the template at k_start
    overshoot_lo_pct: float = NAN  #: transient overshoot at k_lo [%]
    oscillates_lo: float = NAN  #: oscillates at k_lo (1.0 / 0.0)
    verdict_lo: str = ""  #: run verdict at k_lo
    overshoot_hi_pct: float = NAN  #: transient overshoot at k_hi [%]
    oscillates_hi: float = NAN  #: oscillates at k_hi (1.0 / 0.0)
    verdict_hi: str = ""  #: run verdict at k_hi

    @property
    def ratio(self) -> float:
        """k_onset / k_start [-]."""
        return self.k_onset / self.k_start

    def lines(self) -> list[str]:
        """The result in words: the headline line, then the runs at the bracket ends."""
        title = SET_TITLES.get(self.suffix, f"set {self.suffix}")
        if math.isinf(self.k_onset):
            head = f"no onset below {self.k_lo:g} 1/s"
        elif self.k_lo == 0.0:
            head = f"k_onset <= {self.k_hi:g} 1/s (no clean gain found)"
        else:
            head = (f"k_onset = {self.k_onset:.0f} 1/s in [{self.k_lo:.0f}, {self.k_hi:.0f}], "
                    f"k_onset/{self.k_start:g} = {self.ratio:.2f}")  # fmt: skip
        out = [f"onset ({title}): {head}, {self.n_runs} runs"]
        for end, k, ov, osc, v in (
            ("k_lo", self.k_lo, self.overshoot_lo_pct, self.oscillates_lo, self.verdict_lo),
            ("k_hi", self.k_hi, self.overshoot_hi_pct, self.oscillates_hi, self.verdict_hi),
        ):
            if v:
                out.append(f"  at {end} = {k:.1f} 1/s: overshoot {ov:.2f} %, "
                           f"oscillates {osc:g}, verdict {v}")  # fmt: skip
        if self.note:
            out.append(f"  note: {self.note}")
        return out

    def to_json(self) -> dict:
        """Plain dict; non-finite numbers as None (JSON has none)."""
        d = dataclasses.asdict(self)
        d["ratio"] = self.ratio
        return {k: None if isinstance(v, float) and not math.isfinite(v) else v
                for k, v in d.items()}  # fmt: skip


_FIELDS = {f.name: f.type for f in dataclasses.fields(OnsetResult)}


def _value(name: str, raw: object) -> object:
    kind = _FIELDS[name]
    if kind == "str":
        return as_str(raw)
    if kind == "bool":
        return bool(raw)
    if kind == "int":
        return int(raw)  # type: ignore[call-overload]
    return float(raw)  # type: ignore[arg-type]


def write_onset(out: Path, results: Mapping[str, OnsetResult]) -> None:
    """Replace ``/onset`` of the results file by ``results`` (by suffix), atomically;
    ResultsError if its name does not end in ``.h5``/``.hdf5``."""
    out = Path(out)
    check_suffix(out, "-o")
    with replace_atomically(out, beside(out, ".onset.tmp", hidden=True), copy=True) as tmp:
        with h5py.File(tmp, "r+", libver=LIBVER) as f:
            if ONSET_GROUP in f:
                del f[ONSET_GROUP]
            root = f.create_group(ONSET_GROUP, track_order=True)
            for suffix, r in results.items():
                g = root.create_group(r.group or f"ko{suffix}")
                g.attrs.update(dataclasses.asdict(dataclasses.replace(r, suffix=suffix)))


def read_onset(source: str | Path | h5py.File) -> dict[str, OnsetResult]:
    """The onset results of a results file by claim-set suffix ({} if it has none)."""
    with opened(source) as f:
        if ONSET_GROUP not in f:
            return {}
        out = {}
        for g in f[ONSET_GROUP].values():
            kw = {k: _value(k, v) for k, v in g.attrs.items() if k in _FIELDS}
            r = OnsetResult(**kw)  # type: ignore[arg-type]
            out[r.suffix] = r
        return out
