"""The ``frequency_response`` study kind: stepped sines, one run per point.

A group ``kind: frequency_response`` expands to one sine run per controller, mismatch point,
amplitude and frequency (in that order, frequency fastest)::

    groups:
      response:
        kind: frequency_response
        controllers: [nlc, pid, lsfi]      # default: the base case's controller
        frequencies: {from: 1 Hz, to: 100 Hz, n: 13}   # log-spaced (the default), or a list
        amplitudes: [80 N, 2 kN]           # required: small and large
        mean: 4 kN                         # default: F_d(0) of the base reference
        settle: 0.1 s                      # settling window at least (default 0.1 s) ...
        settle_cycles: 1                   # ... and at least this many cycles (default 1)
        cycles: 3                          # cycles measured after it (default 3)
        mismatch:                          # optional, one key at a time, factors on the
          controller.model.beta_e: [0.5, 2]  # controller's belief (the nominal point x1 first)

Each run is ``reference: {kind: sine, offset: mean, amplitude: A, frequency: f}`` from t = 0
(the loop starts at rest at the mean) for ``settling_window(f) + cycles / f`` (whole
samples), with the sim settings of the base case. The magnitude and phase of each point
come from :mod:`ehbench.analysis.frequency` (``ehbench analyse``): one least-squares fit of
the fundamental over the measured cycles. A frequency at or above the Nyquist frequency of
the loop, or with fewer than ``MIN_SAMPLES_PER_CYCLE`` samples per cycle, is an error naming
the key, as is a sine base reference with too few samples per cycle and a ``sine_blocks``
block shorter than its settling window plus one cycle (:func:`check_periodic`).
``docs/spec-format.md`` (Frequency response) describes the format.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ehbench.control import CONTROLLERS
from ehbench.core.units import SIValue, to_si
from ehbench.sim.cycles import SETTLE_CYCLES, SETTLE_S, check_frequency, settling_window
from ehbench.study.keys import Axis, Group, Scale, check_key
from ehbench.study.spec import (
    Spec,
    apply_override,
    build_case,
    line_map,
    parse_override,
    read_yaml,
)

KIND = "frequency_response"
KEYS = (
    "kind",
    "description",
    "controllers",
    "frequencies",
    "amplitudes",
    "mean",
    "settle",
    "settle_cycles",
    "cycles",
    "mismatch",
)
DEFAULT_FREQUENCIES = {"from": 1.0, "to": 100.0, "n": 13}  #: log-spaced, Hz
DEFAULT_CYCLES = 3


@dataclass(frozen=True)
class FrequencyDesign:
    """A parsed ``frequency_response`` group (SI)."""

    study: str
    controllers: tuple[str, ...]
    frequencies: tuple[float, ...]
    amplitudes: tuple[float, ...]
    mean: float
    settle: float
    settle_cycles: float
    cycles: int
    mismatch: tuple[tuple[str, tuple[float, ...]], ...]

    def duration(self, f: float, Ts: float) -> float:
        """Run length [s] of the point at f: the settling window plus the measured cycles,
        rounded up to whole samples."""
        span = settling_window(f, self.settle, self.settle_cycles) + self.cycles / f
        return math.ceil(span / Ts - 1e-9) * Ts

    def points(self) -> list[tuple[tuple[float, ...], str]]:
        """The mismatch points: (factor per mismatch key, name); the nominal one first."""
        keys = [k for k, _ in self.mismatch]
        out = [(tuple(1.0 for _ in keys), "nominal")]
        for j, (key, factors) in enumerate(self.mismatch):
            for fac in factors:
                out.append(
                    (
                        tuple(fac if i == j else 1.0 for i in range(len(keys))),
                        f"{key.rsplit('.', 1)[-1]} x{fac:g}",
                    )
                )
        return out


def _quantity(spec: Spec, path: str, value: Any, unit: str) -> float:
    if isinstance(value, bool):
        raise spec.error(path, f"expected a quantity in {unit}, got {value!r}")
    try:
        x = to_si(value, unit)
    except ValueError as exc:
        raise spec.error(path, str(exc)) from None
    if not math.isfinite(x):
        raise spec.error(path, f"{value!r} is not finite [{unit}]")
    return x


def _positive_list(spec: Spec, path: str, raw: Any, unit: str) -> tuple[float, ...]:
    if not isinstance(raw, list) or not raw:
        raise spec.error(path, f"expected a non-empty list of quantities in {unit}, got {raw!r}")
    out = []
    for j, v in enumerate(raw):
        x = _quantity(spec, f"{path}[{j}]", v, unit)
        if not x > 0:
            raise spec.error(f"{path}[{j}]", f"{v!r} is not > 0 [{unit}]")
        out.append(x)
    return tuple(out)


def _frequencies(spec: Spec, path: str, raw: Any) -> tuple[float, ...]:
    if isinstance(raw, dict):
        unknown = [k for k in raw if k not in ("from", "to", "n")]
        if unknown:
            raise spec.error(f"{path}.{unknown[0]}", "unknown key (expected from, to, n)")
        lo = _quantity(spec, f"{path}.from", raw.get("from", 1.0), "Hz")
        hi = _quantity(spec, f"{path}.to", raw.get("to", 100.0), "Hz")
        n = raw.get("n", 13)
        if isinstance(n, bool) or not isinstance(n, int) or n < 2:
            raise spec.error(f"{path}.n", f"{n!r} is not a whole number >= 2")
        if not 0 < lo < hi:
            raise spec.error(path, f"expected 0 < from < to, got from {lo:g} Hz, to {hi:g} Hz")
        r = math.log(hi / lo)
        return tuple(lo * math.exp(r * j / (n - 1)) for j in range(n))
    return _positive_list(spec, path, raw, "Hz")


def parse_design(spec: Spec, name: str, body: dict[str, Any]) -> FrequencyDesign:
    """The validated design of a ``frequency_response`` group (errors name the key path)."""
    path = f"groups.{name}"
    unknown = [k for k in body if k not in KEYS]
    if unknown:
        raise spec.error(f"{path}.{unknown[0]}", f"unknown key (expected one of {', '.join(KEYS)})")
    if not isinstance(body.get("description", ""), str):
        raise spec.error(f"{path}.description", "expected a string")
    ctl = body.get("controllers", [spec.base.controller_kind])
    if not isinstance(ctl, list) or not ctl:
        raise spec.error(f"{path}.controllers", f"expected a non-empty list of kinds, got {ctl!r}")
    for j, k in enumerate(ctl):
        if k not in CONTROLLERS:
            raise spec.error(
                f"{path}.controllers[{j}]", f"{k!r} is not one of {', '.join(CONTROLLERS)}"
            )
    freqs = _frequencies(spec, f"{path}.frequencies", body.get("frequencies", DEFAULT_FREQUENCIES))
    Ts = spec.base.sim.Ts
    where = "frequencies" if isinstance(body.get("frequencies"), list) else "frequencies.to"
    for j, f in enumerate(freqs):
        p = f"{path}.frequencies[{j}]" if where == "frequencies" else f"{path}.{where}"
        bad = check_frequency(p, f, Ts)
        if bad:
            raise spec.error(p, bad.split(": ", 1)[1])
    if "amplitudes" not in body:
        raise spec.error(f"{path}.amplitudes", "missing (a list of amplitudes, e.g. [80 N, 2 kN])")
    amps = _positive_list(spec, f"{path}.amplitudes", body["amplitudes"], "N")
    mean = (
        _quantity(spec, f"{path}.mean", body["mean"], "N")
        if "mean" in body
        else float(spec.base.reference.initial_force())
    )
    settle = _quantity(spec, f"{path}.settle", body.get("settle", SETTLE_S), "s")
    if settle < 0:
        raise spec.error(f"{path}.settle", f"{settle!r} is not >= 0 [s]")
    sc = body.get("settle_cycles", SETTLE_CYCLES)
    if isinstance(sc, bool) or not isinstance(sc, (int, float)) or not sc >= 0:
        raise spec.error(f"{path}.settle_cycles", f"{sc!r} is not a number >= 0")
    cycles = body.get("cycles", DEFAULT_CYCLES)
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
        raise spec.error(f"{path}.cycles", f"{cycles!r} is not a whole number >= 1")
    mm = body.get("mismatch", {})
    if not isinstance(mm, dict):
        raise spec.error(f"{path}.mismatch", f"expected a mapping of key -> factors, got {mm!r}")
    mismatch = []
    for key, facs in mm.items():
        kp = f"{path}.mismatch.{key}"
        check_key(spec, kp, key)
        if not isinstance(facs, list) or not facs:
            raise spec.error(kp, f"expected a non-empty list of factors, got {facs!r}")
        for j, v in enumerate(facs):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise spec.error(f"{kp}[{j}]", f"a factor must be a number > 0, got {v!r}")
        mismatch.append((str(key), tuple(float(v) for v in facs)))
    return FrequencyDesign(
        name, tuple(ctl), freqs, amps, mean, settle, float(sc), cycles, tuple(mismatch)
    )


def frequency_count(body: Any) -> int:
    """Cases a ``frequency_response`` group expands to, from its raw definition (0 where it
    is malformed: its parsing reports that)."""
    if not isinstance(body, dict):
        return 0
    ctl = body.get("controllers", [None])
    fr = body.get("frequencies", DEFAULT_FREQUENCIES)
    nf = fr.get("n", 13) if isinstance(fr, dict) else len(fr) if isinstance(fr, list) else 0
    amps = body.get("amplitudes", [])
    mm = body.get("mismatch", {})
    npts = 1 + (
        sum(len(v) for v in mm.values() if isinstance(v, list)) if isinstance(mm, dict) else 0
    )
    sizes = (
        len(ctl) if isinstance(ctl, list) else 0,
        nf if isinstance(nf, int) else 0,
        len(amps) if isinstance(amps, list) else 0,
        npts,
    )
    return math.prod(sizes)


def parse_frequency_group(spec: Spec, name: str, body: dict[str, Any]) -> Group:
    """The group as a ``zip`` of explicit axes (controller kind, mismatch factors, amplitude,
    frequency, duration), the sine reference fixed by ``set``."""
    d = parse_design(spec, name, body)
    path = f"groups.{name}"
    rows: list[tuple] = []
    for kind in d.controllers:
        for factors, _ in d.points():
            for a in d.amplitudes:
                for f in d.frequencies:
                    rows.append((kind, factors, a, f, d.duration(f, spec.base.sim.Ts)))
    axes = [Axis("controller.kind", tuple(r[0] for r in rows), f"{path}.controllers")]
    for j, (key, _) in enumerate(d.mismatch):
        axes.append(Axis(key, tuple(Scale(r[1][j]) for r in rows), f"{path}.mismatch.{key}"))
    axes += [
        Axis("reference.amplitude", tuple(SIValue(r[2]) for r in rows), f"{path}.amplitudes"),
        Axis("reference.frequency", tuple(SIValue(r[3]) for r in rows), f"{path}.frequencies"),
        Axis("sim.duration", tuple(SIValue(r[4]) for r in rows), f"{path}.cycles"),
    ]
    ref = {
        "kind": "sine",
        "offset": SIValue(d.mean),
        "amplitude": SIValue(d.amplitudes[0]),
        "frequency": SIValue(d.frequencies[0]),
        "phase": 0.0,
        "t0": 0.0,
    }
    return Group(name, "zip", tuple(axes), (("reference", ref),), body.get("description", ""))


def designs_of(spec: Spec) -> list[FrequencyDesign]:
    """The designs of a spec's ``frequency_response`` groups, in spec order."""
    raw = spec.doc.get("groups")
    if not isinstance(raw, dict):
        return []
    return [
        parse_design(spec, n, b)
        for n, b in raw.items()
        if isinstance(b, dict) and b.get("kind") == KIND
    ]


def spec_from_stored(name: str, text: str, overrides: list[str]) -> Spec:
    """The spec a results file was run from (its stored text and ``--set`` overrides)."""
    doc = read_yaml(text, name)
    for item in overrides:
        apply_override(doc, *parse_override(item))
    return Spec(
        name=name,
        text=text,
        doc=doc,
        base=build_case(doc, label="base"),
        overrides=tuple(overrides),
        lines=line_map(text),
    )
