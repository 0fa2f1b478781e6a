"""Per-cycle metrics of a run with a periodic reference (sine, blocks of sines), as pure
functions over arrays: what a fatigue-test controller reports cycle by cycle.

A *cycle* is one period ``[t0 + k/f, t0 + (k + 1)/f)`` of the reference from its start t0;
only cycles wholly inside the data are scored. Per cycle, over its samples:

- ``peak_error_N`` / ``valley_error_N``: max F - max F_d and min F - min F_d [N], also in % of
  the commanded amplitude (``peak_error_pct``, ``valley_error_pct``);
- ``mean_error_N``: the mean level of F minus that of F_d, from the fit below [N];
- ``amplitude_ratio`` and ``phase_lag_deg`` / ``phase_lag_ms`` of the fundamental: a
  least-squares fit of ``c + a cos(w t) + b sin(w t)`` (plus harmonics 2..H) to F and to F_d
  over the cycle's samples, ratio |F_1| / |F_d1|, lag arg(F_d1) - arg(F_1) wrapped to
  (-180, 180] deg (positive: F behind), in ms ``lag / (360 f)``. The fit is the one-cycle
  DFT when a cycle holds a whole number of samples, and stays exact when it does not;
- ``thd_pct``: ``100 sqrt(sum_{k>=2} |F_k|^2) / |F_1|`` over harmonics below the Nyquist
  frequency (at most `MAX_HARMONIC`).

A cycle is *settled* when it starts at least the settling window after the start of its
block: ``max(SETTLE_S, SETTLE_CYCLES / f)`` (:func:`settling_window`). The run summaries
(:func:`cyclic_summary`) are over the settled cycles: ``amplitude_error_pct`` (mean of
``100 (ratio - 1)``), ``mean_error_N``, ``phase_lag_deg``, ``phase_lag_ms``, ``peak_error_pct``,
``valley_error_pct`` (means), ``thd_pct`` (one fit over all settled cycles of each block, the
largest over the blocks) and ``cycles_to_settle``: the number of cycles of a block before the
first one from which the amplitude error stays within `SETTLE_BAND_PCT` (1 %) of the
commanded amplitude to the block's end (the largest over the blocks; NaN if a block ends
outside the band), and ``cycles_to_steady``, the same against the block's own settled
amplitude error (its mean over the settled cycles) instead of zero: how long the amplitude
takes to stop changing, whether or not it is right. ``docs/metrics.md`` (Cyclic metrics)
gives every definition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

SETTLE_S = 0.1  #: settling window at least this long [s]
SETTLE_CYCLES = 1.0  #: ... and at least this many cycles [-]
SETTLE_BAND_PCT = 1.0  #: cycles_to_settle: |amplitude error| within 1 % of the amplitude
MAX_HARMONIC = 10  #: highest harmonic fitted (and counted in the THD) [-]
MIN_SAMPLES_PER_CYCLE = 10  #: a sine needs at least this many samples per cycle [-]
CYCLIC_KINDS = ("sine", "sine_blocks")  #: reference kinds scored cycle by cycle

CYCLE_KEYS = (
    "block",
    "cycle",
    "t_start",
    "amplitude_N",
    "peak_cmd_N",
    "peak_N",
    "valley_cmd_N",
    "valley_N",
    "peak_error_N",
    "valley_error_N",
    "peak_error_pct",
    "valley_error_pct",
    "mean_error_N",
    "amplitude_ratio",
    "amplitude_error_pct",
    "phase_lag_deg",
    "phase_lag_ms",
    "thd_pct",
    "settled",
)
SUMMARY_KEYS = (
    "amplitude_error_pct",
    "mean_error_N",
    "phase_lag_deg",
    "phase_lag_ms",
    "peak_error_pct",
    "valley_error_pct",
    "thd_pct",
    "cycles_to_settle",
    "cycles_to_steady",
    "settled_cycles",
)

NAN = float("nan")


@dataclass(frozen=True)
class Block:
    """A run of cycles of one amplitude: start [s], frequency [Hz], mean and amplitude [N],
    number of whole cycles (None: to the end of the data)."""

    t_start: float
    frequency: float
    offset: float
    amplitude: float
    n_cycles: int | None


def settling_window(
    frequency: float, settle_s: float = SETTLE_S, settle_cycles: float = SETTLE_CYCLES
) -> float:
    """Settling window [s] after the start of a block: max(settle_s, settle_cycles / f)."""
    return max(settle_s, settle_cycles / frequency)


def blocks_of(kind: str, reference: object) -> tuple[Block, ...]:
    """The blocks of a periodic reference (``sine``: one block to the end of the data;
    ``sine_blocks``: one per amplitude); () for any other kind."""
    r: object = reference
    if kind == "sine":
        return (Block(r.t0, r.frequency, r.offset, abs(r.amplitude), None),)  # type: ignore[attr-defined]
    if kind == "sine_blocks":
        starts = r.block_starts()  # type: ignore[attr-defined]
        return tuple(
            Block(starts[j], r.frequency, r.offset, abs(a), n)  # type: ignore[attr-defined]
            for j, (a, n) in enumerate(zip(r.amplitudes, r.cycles, strict=True))  # type: ignore[attr-defined]
        )
    return ()


def harmonics_below_nyquist(frequency: float, dt: float) -> int:
    """Harmonics 1..H of ``frequency`` below the Nyquist frequency 1/(2 dt), H <= MAX_HARMONIC."""
    return max(1, min(MAX_HARMONIC, int(math.ceil(0.5 / (dt * frequency)) - 1)))


def fit_harmonics(t: np.ndarray, y: np.ndarray, frequency: float, n_harm: int) -> np.ndarray:
    """Least-squares ``c + sum_k (a_k cos(k w t) + b_k sin(k w t))``: the complex
    amplitudes ``X_k = b_k + j a_k`` (so y = c + sum |X_k| sin(k w t + arg X_k)) for
    k = 0..n_harm (X_0 = c)."""
    w = 2.0 * math.pi * frequency
    cols = [np.ones_like(t)]
    for k in range(1, n_harm + 1):
        cols += [np.cos(k * w * t), np.sin(k * w * t)]
    M = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(M, y, rcond=None)
    X = np.empty(n_harm + 1, dtype=complex)
    X[0] = coef[0]
    X[1:] = coef[2::2] + 1j * coef[1::2]
    return X


def _thd(X: np.ndarray) -> float:
    a1 = abs(X[1])
    return 100.0 * float(np.sqrt(np.sum(np.abs(X[2:]) ** 2))) / a1 if a1 > 0 else NAN


def _wrap_deg(x: float) -> float:
    return float(-((-x + 180.0) % 360.0 - 180.0))


def response_of(
    t: np.ndarray, F: np.ndarray, F_d: np.ndarray, frequency: float, n_harm: int
) -> dict[str, float]:
    """Fundamental of F against F_d over the given samples: ratio, lag [deg, ms], mean error
    [N] and THD of F [%] (one least-squares fit of each, module docstring)."""
    XF = fit_harmonics(t, F, frequency, n_harm)
    XD = fit_harmonics(t, F_d, frequency, n_harm)
    ratio = abs(XF[1]) / abs(XD[1]) if abs(XD[1]) > 0 else NAN
    lag = _wrap_deg(math.degrees(np.angle(XD[1]) - np.angle(XF[1])))
    return {
        "amplitude_ratio": float(ratio),
        "phase_lag_deg": lag,
        "phase_lag_ms": 1e3 * lag / (360.0 * frequency),
        "mean_error_N": float(XF[0].real - XD[0].real),
        "thd_pct": _thd(XF),
    }


def _valid(t: np.ndarray, F: np.ndarray, F_d: np.ndarray) -> tuple[np.ndarray, ...]:
    n = min(t.size, F.size, F_d.size)
    t, F, F_d = (np.asarray(a, dtype=float)[:n] for a in (t, F, F_d))
    bad = np.flatnonzero(~(np.isfinite(t) & np.isfinite(F) & np.isfinite(F_d)))
    n = int(bad[0]) if bad.size else n
    return t[:n], F[:n], F_d[:n]


def cycle_table(
    t: np.ndarray,
    F: np.ndarray,
    F_d: np.ndarray,
    blocks: tuple[Block, ...],
    settle_s: float = SETTLE_S,
    settle_cycles: float = SETTLE_CYCLES,
) -> list[dict[str, float]]:
    """One row per whole cycle in the data (keys `CYCLE_KEYS`), block by block."""
    t, F, F_d = _valid(t, F, F_d)
    if t.size < 2:
        return []
    dt = float(t[1] - t[0])
    eps = 1e-6 * dt
    rows: list[dict[str, float]] = []
    for b, blk in enumerate(blocks):
        period = 1.0 / blk.frequency
        n_harm = harmonics_below_nyquist(blk.frequency, dt)
        settle = settling_window(blk.frequency, settle_s, settle_cycles)
        k = 0
        while blk.n_cycles is None or k < blk.n_cycles:
            ts = blk.t_start + k * period
            te = ts + period
            if te > t[-1] + dt - eps:  # the cycle's last sample is at te - dt
                break
            sel = (t >= ts - eps) & (t < te - eps)
            tc, Fc, Dc = t[sel], F[sel], F_d[sel]
            r = response_of(tc - blk.t_start, Fc, Dc, blk.frequency, n_harm)
            pk_c, vl_c = float(Dc.max()), float(Dc.min())
            pk, vl = float(Fc.max()), float(Fc.min())
            amp = blk.amplitude
            rows.append(
                {
                    "block": float(b),
                    "cycle": float(k),
                    "t_start": ts,
                    "amplitude_N": amp,
                    "peak_cmd_N": pk_c,
                    "peak_N": pk,
                    "valley_cmd_N": vl_c,
                    "valley_N": vl,
                    "peak_error_N": pk - pk_c,
                    "valley_error_N": vl - vl_c,
                    "peak_error_pct": 100.0 * (pk - pk_c) / amp if amp > 0 else NAN,
                    "valley_error_pct": 100.0 * (vl - vl_c) / amp if amp > 0 else NAN,
                    "mean_error_N": r["mean_error_N"],
                    "amplitude_ratio": r["amplitude_ratio"],
                    "amplitude_error_pct": 100.0 * (r["amplitude_ratio"] - 1.0),
                    "phase_lag_deg": r["phase_lag_deg"],
                    "phase_lag_ms": r["phase_lag_ms"],
                    "thd_pct": r["thd_pct"],
                    "settled": float(ts - blk.t_start >= settle - eps),
                }
            )
            k += 1
    return rows


def _cycles_to_settle(errors: np.ndarray) -> float:
    """Cycles before the first one from which |error| <= SETTLE_BAND_PCT to the end."""
    out = np.flatnonzero(~(np.abs(errors) <= SETTLE_BAND_PCT))
    if out.size == 0:
        return 0.0
    last = int(out[-1])
    return NAN if last == errors.size - 1 else float(last + 1)


def cyclic_summary(
    t: np.ndarray,
    F: np.ndarray,
    F_d: np.ndarray,
    blocks: tuple[Block, ...],
    rows: list[dict[str, float]] | None = None,
) -> dict[str, float]:
    """Run summaries over the settled cycles (keys `SUMMARY_KEYS`; NaN where there are no
    settled cycles). ``rows`` is :func:`cycle_table` of the same data when already known."""
    rows = cycle_table(t, F, F_d, blocks) if rows is None else rows
    settled = [r for r in rows if r["settled"] > 0.5]
    out = dict.fromkeys(SUMMARY_KEYS, NAN)
    out["settled_cycles"] = float(len(settled))
    if not settled:
        return out
    for key in (
        "amplitude_error_pct",
        "mean_error_N",
        "phase_lag_deg",
        "phase_lag_ms",
        "peak_error_pct",
        "valley_error_pct",
    ):
        out[key] = float(np.mean([r[key] for r in settled]))
    t, F, F_d = _valid(t, F, F_d)
    dt = float(t[1] - t[0])
    eps = 1e-6 * dt
    thd, settle, steady = [], [], []
    for b, blk in enumerate(blocks):
        mine = [r for r in rows if int(r["block"]) == b]
        if not mine:
            continue
        settle.append(_cycles_to_settle(np.array([r["amplitude_error_pct"] for r in mine])))
        ok = [r for r in mine if r["settled"] > 0.5]
        if ok:  # against the block's own settled amplitude error instead of 0
            err = np.array([r["amplitude_error_pct"] for r in mine])
            steady.append(_cycles_to_settle(err - np.mean([r["amplitude_error_pct"] for r in ok])))
            ts, te = ok[0]["t_start"], ok[-1]["t_start"] + 1.0 / blk.frequency
            sel = (t >= ts - eps) & (t < te - eps)
            n_harm = harmonics_below_nyquist(blk.frequency, dt)
            X = fit_harmonics(t[sel] - blk.t_start, F[sel], blk.frequency, n_harm)
            thd.append(_thd(X))
    out["thd_pct"] = max(thd) if thd else NAN
    out["cycles_to_settle"] = NAN if any(math.isnan(s) for s in settle) else max(settle)
    out["cycles_to_steady"] = (
        NAN if any(math.isnan(s) for s in steady) or not steady else max(steady)
    )
    return out


def settled_response(
    t: np.ndarray,
    F: np.ndarray,
    F_d: np.ndarray,
    block: Block,
    settle_s: float = SETTLE_S,
    settle_cycles: float = SETTLE_CYCLES,
) -> dict[str, float]:
    """The response of one block over all its settled whole cycles at once (one fit): what a
    frequency-response point reports (:func:`response_of` keys and ``cycles``)."""
    t, F, F_d = _valid(t, F, F_d)
    dt = float(t[1] - t[0])
    eps = 1e-6 * dt
    period = 1.0 / block.frequency
    start = (
        block.t_start
        + math.ceil(settling_window(block.frequency, settle_s, settle_cycles) / period - 1e-9)
        * period
    )
    n = int(math.floor((t[-1] + dt - start) / period + 1e-9))
    if block.n_cycles is not None:
        n = min(n, block.n_cycles - int(round((start - block.t_start) / period)))
    if n < 1:
        return {
            **dict.fromkeys(
                ("amplitude_ratio", "phase_lag_deg", "phase_lag_ms", "mean_error_N", "thd_pct"), NAN
            ),
            "cycles": 0.0,
        }
    sel = (t >= start - eps) & (t < start + n * period - eps)
    r = response_of(
        t[sel] - block.t_start,
        F[sel],
        F_d[sel],
        block.frequency,
        harmonics_below_nyquist(block.frequency, dt),
    )
    return {**r, "cycles": float(n)}


def check_frequency(path: str, f: float, Ts: float) -> str | None:
    """The problem with a sine of frequency f [Hz] in a loop sampled at Ts [s], or None:
    at or above the Nyquist frequency, or fewer than MIN_SAMPLES_PER_CYCLE samples a cycle."""
    nyquist, loop = 0.5 / Ts, f"the {1e-3 / Ts:g} kHz loop (sim.Ts = {Ts * 1e3:g} ms)"
    if f >= nyquist:
        return (
            f"{path}: {f:g} Hz is at or above the Nyquist frequency {nyquist:g} Hz of "
            f"{loop}, expected < {nyquist:g} Hz"
        )
    if 1.0 / (f * Ts) < MIN_SAMPLES_PER_CYCLE - 1e-9:
        fmax = 1.0 / (MIN_SAMPLES_PER_CYCLE * Ts)
        return (
            f"{path}: {f:g} Hz has {1.0 / (f * Ts):.3g} samples per cycle in {loop}, "
            f"expected >= {MIN_SAMPLES_PER_CYCLE} (f <= {fmax:g} Hz)"
        )
    return None


def check_periodic(case: Any) -> str | None:
    """The problem with a case's periodic reference (sine, sine_blocks), or None: too few
    samples per cycle, or a block shorter than its settling window plus one cycle."""
    ref, Ts = case.reference, case.sim.Ts
    if case.reference_kind not in ("sine", "sine_blocks"):
        return None
    bad = check_frequency("reference.frequency", ref.frequency, Ts)
    if bad or case.reference_kind != "sine_blocks":
        return bad
    need = settling_window(ref.frequency) * ref.frequency + 1.0
    for j, n in enumerate(ref.cycles):
        if n < need - 1e-9:
            return (
                f"reference.cycles[{j}]: {n} cycles at {ref.frequency:g} Hz "
                f"({n / ref.frequency * 1e3:g} ms) are shorter than the settling window "
                f"{settling_window(ref.frequency) * 1e3:g} ms plus one cycle, expected "
                f">= {math.ceil(need - 1e-9)}"
            )
    return None
