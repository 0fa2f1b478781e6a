"""Decoding stored cases for the report: zoom windows around the reference's steps, legend
labels and colours of runs, run verdicts, the names of the claim sets' references, and the
open results file with its cached case reads."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ehbench import store
from ehbench.analysis import claims as cl
from ehbench.analysis.case import reference_events
from ehbench.report import figures as fg
from ehbench.store import RunRecord

DEFAULT_WINDOW_S = 0.05  #: half width of a zoom window when the reference has none [s]
WINDOW_AFTER = 3.0  #: a zoom window runs to t0 + this x the transition half width
#: (symbol for figures, scale SI -> display, display unit) of the keys the labels know.
VALUE_FORMATS: dict[str, tuple[str, float, str]] = {
    cl.KO_KEY: ("$k_o$", 1.0, "1/s"),
    cl.BETA_KEY: (r"$\beta_e$", 1e-6, "MPa"),
    cl.CV_KEY: ("$C_v$", 1e6, "cm$^3$/(s mA MPa$^{0.5}$)"),
    cl.CL_KEY: ("$C_L$", 1e12, "cm$^3$/(s MPa)"),
}


def windows(case: Mapping[str, Any]) -> list[fg.Window]:
    """Zoom windows around each step of the case's reference, or the whole run."""
    duration = float(case.get("sim", {}).get("duration", math.nan))
    out = []
    for e in reference_events(case):
        hw = e.half_width or DEFAULT_WINDOW_S
        stop = e.t0 + WINDOW_AFTER * hw
        if e.t_next is not None:
            stop = min(stop, e.t_next - (e.half_width or 0.0))
        if math.isfinite(duration):
            stop = min(stop, duration)
        name = "application" if e.label == "apply" else "removal"
        out.append(
            fg.Window(
                f"{name} of the step ({e.F_from / 1e3:g} -> {e.F_to / 1e3:g} kN, t0 = {e.t0:g} s)",
                max(0.0, e.t0 - hw),
                stop,
                e.t0,
                e.F_from,
                e.F_to,
            )
        )
    return out or [fg.Window("whole run", 0.0, duration if math.isfinite(duration) else 1.0)]


# --- verdicts and the references of the claim sets ---

VERDICT_ORDER = ("ok", "limit_cycle", "saturated", "unstable", "error", "n/a")
SET_NAMES = {"_alt": "second reference"}  #: claim-set suffix -> what its groups change


def verdict_of(rec: Any) -> str:
    """A run's closed-loop verdict: ``rec.verdict`` (``ehbench.store.RunRecord.verdict``);
    for a record without one, what the store gives files written before verdicts existed:
    'unstable' or 'error' from the status, else 'n/a'. The report's only access to it."""
    verdict = getattr(rec, "verdict", "")
    if verdict:
        return str(verdict)
    cls = store.status_class(rec.status)
    return cls if cls != "ok" else "n/a"


def verdict_counts(records: Sequence[Any]) -> dict[str, int]:
    """Runs per verdict, each run counted once; `VERDICT_ORDER` first, no zero counts."""
    seen = {r.run_id: verdict_of(r) for r in records}
    counts: dict[str, int] = {}
    for v in sorted(seen.values(), key=lambda v: (VERDICT_ORDER + (v,)).index(v)):
        counts[v] = counts.get(v, 0) + 1
    return counts


def reference_label(case: Mapping[str, Any]) -> str:
    """The stored reference's level and time constant, e.g. 'F1 = 5 kN, T = 0.03 s'
    (its step sizes when it has no F1, '' when it has neither)."""
    ref = case.get("reference", {})
    parts = []
    if isinstance(ref.get("F1"), (int, float)):
        parts.append(f"F1 = {ref['F1'] / 1e3:g} kN")
    else:
        parts += [f"step {e.F_from / 1e3:g} -> {e.F_to / 1e3:g} kN" for e in reference_events(case)]
    if isinstance(ref.get("T"), (int, float)):
        parts.append(f"T = {ref['T']:g} s")
    return ", ".join(parts)


def set_name(suffix: str) -> str:
    """What a claim set's suffix changes ('second reference' for '_alt' and '_alt@x'), ''."""
    return SET_NAMES.get(suffix.partition(cl.VARIANT_SEP)[0], "")


def set_heading(suffix: str, case: Mapping[str, Any] | None) -> str:
    """What a claim set's suffix means, with its stored reference: 'second reference: F1 =
    5 kN, T = 0.03 s' for '_alt' (also before a rig variant, '_alt@x'); '' for others."""
    name = set_name(suffix)
    label = reference_label(case) if name and case is not None else ""
    return f"{name}: {label}" if label else name


# --- labels and colours ---


def value_label(rec: RunRecord, key: str | None) -> str:
    """Legend label of a run: its controller (key None), its value of ``key`` with units,
    or its case label (key '')."""
    if key is None:
        return rec.controller.upper()
    given, value = rec.given.get(key), rec.params.get(key)
    sym, scale, unit = VALUE_FORMATS.get(key, (key.split(".")[-1], 1.0, ""))
    if isinstance(given, dict) and "scale" in given:
        shown = f" ({value * scale:.4g} {unit})" if isinstance(value, float) else ""
        return f"{sym} x {given['scale']:g}{shown}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{sym} = {value * scale:.4g} {unit}".rstrip()
    prefix = f"{rec.study}: "
    return rec.label[len(prefix) :] if rec.label.startswith(prefix) else rec.label


def varied_key(recs: Sequence[RunRecord]) -> str | None:
    """How a group's runs differ: None (controller kind), a dotted key, or '' (several)."""
    keys = list(dict.fromkeys(k for r in recs for k in r.params))
    if keys == ["controller.kind"]:
        return None
    return keys[0] if len(keys) == 1 else ""


def colours(recs: Sequence[RunRecord], key: str | None) -> list[str]:
    """Fixed colours per controller kind (key None), else one per grid value index."""
    if key is None:
        return [fg.controller_colour(r.controller) for r in recs]
    return fg.grid_colours(len(recs))


# --- the reader: one open file, cached cases ---


class Reader:
    """The open results file with the few reads the report makes (cases cached)."""

    def __init__(self, f: Any) -> None:
        self.f = f
        self._cases: dict[str, dict[str, Any]] = {}

    def case(self, run_id: str) -> dict[str, Any]:
        if run_id not in self._cases:
            self._cases[run_id] = store.read_case(self.f, run_id)
        return self._cases[run_id]

    def trajectory(self, rec: RunRecord) -> tuple[dict[str, np.ndarray] | None, str]:
        """The run's stored channels, or (None, why not)."""
        if store.status_class(rec.status) == store.ERROR:
            msg = f" ({rec.message[:60]})" if rec.message else ""
            return None, f"{rec.status}{msg}"
        try:
            return store.read_trajectory(self.f, rec.run_id), ""
        except store.ResultsError as exc:
            return None, str(exc)

    def trace(
        self, rec: RunRecord, label: str, colour: str, nominal: bool
    ) -> tuple[fg.Trace | None, str]:
        """The run as a Trace (its verdict, settled levels; unstable runs with a note), or
        (None, why it is not drawn)."""
        tr, why = self.trajectory(rec)
        if tr is None:
            return None, f"{label}: {why}"
        note = ""
        if rec.status != "ok":
            ok = np.all([np.isfinite(v) for k, v in tr.items() if k != "t"], axis=0)
            t_stop = float(tr["t"][np.flatnonzero(ok)[-1]]) if ok.any() else math.nan
            note = fg.unstable_note(t_stop)
        channels = {k: v for k, v in tr.items() if k != "t"}
        settled = settled_levels(self.case(rec.run_id), rec.metrics)
        return fg.Trace(
            label, colour, tr["t"], channels, nominal, note, verdict_of(rec), settled
        ), ""


def settled_levels(case: Mapping[str, Any], metrics: Mapping[str, float]) -> tuple[float, ...]:
    """A run's settled level [N] per window of `windows`: the step's target plus the stored
    steady-state error (``steady_state_error_N``, ``_down`` for the removal); NaN for a
    step the metrics do not score (only the first application and removal are)."""
    out, seen = [], set()
    for e in reference_events(case):
        suffix = "" if e.label == "apply" else "_down"
        err = (
            metrics.get("steady_state_error_N" + suffix, math.nan)
            if suffix not in seen
            else math.nan
        )
        seen.add(suffix)
        out.append(e.F_to + float(err))
    return tuple(out)
