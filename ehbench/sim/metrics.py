"""Step and tracking metrics of a force-control run, as pure functions over arrays.

Inputs are sample times ``t`` [s] (uniform), the output force ``F`` [N], the reference
``F_ref`` [N], the applied valve current ``i`` [A], the piston position ``x`` [m], and the
step events of the reference (`ehbench.reference.StepEvent`).

Each step event is scored over its *window*: from ``t0 - half_width`` (before the step
starts to move) to ``t_next - half_width`` (before the next step starts to move), or to the
end of the run for the last event. Step metrics are measured from the step's initial
level ``F_from`` toward the commanded level ``F_to``, relative to the step size
``|F_to - F_from|``; overshoot and settling are taken around the *settled level* (the mean
of F over the steady window at the end of the window), as python-control's ``step_info``
takes them around the final value. ``docs/metrics.md`` gives every definition and the
mapping onto ``step_info``.

A run whose data stop before the end of a window (arrays shorter than the events need,
or non-finite values after a divergence) never raises: only the rise time, if both of its
crossings are in the data, is reported; the other metrics of that window are NaN.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ehbench.reference import StepEvent

METRIC_KEYS: tuple[str, ...] = (
    "lag_s",
    "lag_10_s",
    "lag_90_s",
    "overshoot_pct",
    "overshoot_target_pct",
    "undershoot_pct",
    "peak_time_s",
    "rise_time_s",
    "ref_rise_time_s",
    "settling_time_s",
    "steady_state_error_N",
    "max_error_N",
    "iae_transition_Ns",
    "oscillates",
    "band_exits",
    "peak_current_mA",
    "max_travel_mm",
    "iae_Ns",
    "rms_error_N",
    "oscillation_count",
    "chatter_rate_hz",
)
ALL_METRIC_KEYS: tuple[str, ...] = METRIC_KEYS + tuple(f"{k}_down" for k in METRIC_KEYS)

#: The headline metrics, the one list that terminal tables and the nightly history show:
#: key -> (title, unit shown, scale from the key's unit to the unit shown).
HEADLINE: dict[str, tuple[str, str, float]] = {
    "overshoot_pct": ("overshoot", "%", 1.0),
    "rise_time_s": ("rise time 10-90 %", "ms", 1e3),
    "settling_time_s": ("settling time 2 %", "ms", 1e3),
    "steady_state_error_N": ("steady-state error", "N", 1.0),
    "peak_current_mA": ("peak current", "mA", 1.0),
    "max_travel_mm": ("max travel", "mm", 1.0),
}

RISE_LIMITS = (0.1, 0.9)  #: rise time from 10 % to 90 % of the step [-]
SETTLING_BAND = 0.02  #: settling band, fraction of |F_to - F_from| [-]
OSCILLATION_DEAD_BAND = 0.005  #: excursions smaller than this fraction of the step are noise
SS_FRACTION = 0.2  #: default steady-state window, fraction of the step window [-]
SS_MAX = 0.1  #: default steady-state window at most [s]
LAG_LEVELS = {"lag_10_s": 0.1, "lag_s": 0.5, "lag_90_s": 0.9}  #: lag crossing levels [-]
TRANSITION_HALF_WIDTHS = 3.0  #: transition window ends at t0 + 3 half widths (or earlier)
OSCILLATION_EXITS = 3  #: band exits from which a response "oscillates" [-]
PEAK_TIE = 1e-9  #: samples this close to the peak (fraction of the step) tie with it [-]
CHATTER_HYSTERESIS = 0.02  #: chatter threshold h, fraction of the window's peak |i| [-]

NAN = float("nan")


# --- one metric per function, over arrays already cut to the window --------------------


def overshoot_pct(F: np.ndarray, F_from: float, F_to: float, F_set: float) -> float:
    """Transient overshoot beyond the settled level F_set [% of |F_to - F_from|].

    ``100 max(0, max(sign(d) (F - F_set))) / |d|``, ``d = F_to - F_from``; 0 if F never
    passes F_set in the step direction. F_set is the mean of F over the steady window.
    """
    d = F_to - F_from
    beyond = float(np.max(np.sign(d) * (F - F_set)))
    return 100.0 * max(beyond, 0.0) / abs(d)


def overshoot_target_pct(F: np.ndarray, F_from: float, F_to: float) -> float:
    """Largest excursion of F beyond the command F_to in the step direction [% of |d|].

    ``100 max(0, max(sign(d) (F - F_to))) / |d|``; 0 if F never passes F_to.
    """
    return overshoot_pct(F, F_from, F_to, F_to)


def undershoot_pct(F: np.ndarray, F_from: float, F_to: float) -> float:
    """Largest excursion against the step direction beyond the initial level F[0] [% of |d|].

    ``100 max(0, max(-sign(d) (F - F[0]))) / |d|`` over the window (as step_info's
    Undershoot, which measures from the response's own start).
    """
    d = F_to - F_from
    below = float(np.max(-np.sign(d) * (F - F[0])))
    return 100.0 * max(0.0, below) / abs(d)


def peak_time_s(t: np.ndarray, F: np.ndarray, F_from: float, F_to: float, t0: float) -> float:
    """Time [s] from t0 of the peak of ``y = sign(d) (F - F_from)``, at a sample time.

    The first sample with ``y >= max(y) - 1e-9 |d|``: step_info's PeakTime (the sample of
    the maximum) for a definite peak; on a plateau flat to rounding, the time the plateau
    is reached rather than whichever sample rounding makes the largest.
    """
    d = F_to - F_from
    y = np.sign(d) * (F - F_from)
    return float(t[int(np.argmax(y >= np.max(y) - PEAK_TIE * abs(d)))] - t0)


def _crossing(t: np.ndarray, y: np.ndarray, level: float, start: int = 0) -> tuple[float, int]:
    """First time y rises to ``level`` at or after sample ``start``, linearly interpolated.

    Returns (time [s], index of the first sample >= level); (NaN, -1) if y never gets there
    or is already there at the first sample (the crossing is then not in the data).
    """
    above = y[start:] >= level
    if not above.size:
        return NAN, -1
    first = int(np.argmax(above))  # the first True, or 0 if there is none
    if not above[first] or first + start == 0:
        return NAN, -1
    k = first + start
    frac = (level - y[k - 1]) / (y[k] - y[k - 1])
    return float(t[k - 1] + frac * (t[k] - t[k - 1])), k


def rise_time_s(t: np.ndarray, F: np.ndarray, F_from: float, F_to: float) -> float:
    """10-90 % rise time [s] of F from F_from toward F_to.

    Time from the first crossing of ``F_from + 0.1 (F_to - F_from)`` to the first later
    crossing of ``F_from + 0.9 (F_to - F_from)``, each linearly interpolated between
    samples. NaN if a level is never reached in the window.
    """
    d = F_to - F_from
    y = (F - F_from) / d  # 0 at the initial level, 1 at the command, for either direction
    t10, k10 = _crossing(t, y, RISE_LIMITS[0])
    if k10 < 0:
        return NAN
    t90, _ = _crossing(t, y, RISE_LIMITS[1], start=k10)
    return t90 - t10


def lag_s(
    t: np.ndarray, F: np.ndarray, F_ref: np.ndarray, F_from: float, F_to: float, level: float
) -> float:
    """Lag [s] of F behind F_ref at ``level`` (fraction of the step; 0.5 for `lag_s`).

    First crossing of ``F_from + level (F_to - F_from)`` by F minus that by F_ref, each
    linearly interpolated; positive = F behind. NaN if either crossing is not in the window.
    """
    d = F_to - F_from
    t_F, _ = _crossing(t, (F - F_from) / d, level)
    t_ref, _ = _crossing(t, (F_ref - F_from) / d, level)
    return t_F - t_ref


def settling_time_s(
    t: np.ndarray, F: np.ndarray, F_from: float, F_to: float, F_set: float, t0: float
) -> float:
    """2 % settling time [s] around the settled level F_set, measured from the step centre t0.

    Time after t0 at which F enters, and then stays inside until the end of the window,
    the band ``|F - F_set| <= 0.02 |F_to - F_from|``; the entry is linearly interpolated on
    the band edge. NaN if F is outside the band at the end of the window.
    """
    band = SETTLING_BAND * abs(F_to - F_from)
    outside = np.flatnonzero(np.abs(F - F_set) > band)
    if outside.size == 0:
        return float(t[0] - t0)
    j = int(outside[-1])
    if j == F.size - 1:
        return NAN
    edge = F_set + math.copysign(band, F[j] - F_set)
    frac = (edge - F[j]) / (F[j + 1] - F[j])
    return float(t[j] + frac * (t[j + 1] - t[j]) - t0)


def steady_state_error_N(t: np.ndarray, F: np.ndarray, F_to: float, duration: float) -> float:
    """Mean of F - F_to [N] over the last ``duration`` [s] of the window; sign kept."""
    last = t >= t[-1] - duration
    return float(np.mean(F[last] - F_to))


def settled_level_N(t: np.ndarray, F: np.ndarray, duration: float) -> float:
    """Mean of F [N] over the last ``duration`` [s] of the window (the steady window)."""
    return float(np.mean(F[t >= t[-1] - duration]))


def max_error_N(F: np.ndarray, F_ref: np.ndarray) -> float:
    """Largest |F_ref - F| [N] (over the transition window, as cut by the caller)."""
    return float(np.max(np.abs(F_ref - F)))


def band_exits(F: np.ndarray, F_from: float, F_to: float, F_set: float) -> float:
    """Exits of F from the 2 % band around F_set after first entering it [-].

    Inside: ``|F - F_set| <= 0.02 |F_to - F_from|``; an exit is a sample inside followed
    by one outside. 0 if F never enters the band.
    """
    inside = np.abs(F - F_set) <= SETTLING_BAND * abs(F_to - F_from)
    first = np.flatnonzero(inside)
    if first.size == 0:
        return 0.0
    s = inside[first[0] :]
    return float(np.count_nonzero(s[:-1] & ~s[1:]))


def peak_current_mA(i: np.ndarray) -> float:
    """Largest |i| in the window [mA] (i in [A])."""
    return 1e3 * float(np.max(np.abs(i)))


def max_travel_mm(x: np.ndarray) -> float:
    """Largest |x - x(window start)| in the window [mm] (x in [m])."""
    return 1e3 * float(np.max(np.abs(x - x[0])))


def iae_Ns(t: np.ndarray, F: np.ndarray, F_ref: np.ndarray) -> float:
    """Integral of |F - F_ref| over the window, trapezoid rule [N s]."""
    return float(np.trapezoid(np.abs(F - F_ref), t))


def rms_error_N(F: np.ndarray, F_ref: np.ndarray) -> float:
    """Root mean square of F - F_ref over the window samples [N]."""
    return float(np.sqrt(np.mean((F - F_ref) ** 2)))


def _band_signs(y: np.ndarray, dead_band: float) -> np.ndarray:
    """Signs of y outside +-dead_band, samples inside the dead band dropped."""
    s = np.where(y > dead_band, 1, np.where(y < -dead_band, -1, 0))
    return s[s != 0]


def oscillation_count(F: np.ndarray, F_from: float, F_to: float) -> float:
    """Sign changes of F - F_to after the first peak beyond F_to [-].

    Samples within 0.5 % of |F_to - F_from| of F_to are ignored (noise). Counting starts
    at the first excursion beyond F_to in the step direction (the first overshoot peak),
    so the approach from F_from is not counted; 0 if F never passes F_to.
    """
    d = F_to - F_from
    s = _band_signs(np.sign(d) * (F - F_to) / abs(d), OSCILLATION_DEAD_BAND)
    first = np.flatnonzero(s > 0)
    if first.size == 0:
        return 0.0
    s = s[first[0] :]
    return float(np.count_nonzero(s[1:] != s[:-1]))


def chatter_rate_hz(t: np.ndarray, i: np.ndarray) -> float:
    """Sign changes of the current i with hysteresis, per second of the window [1/s].

    With ``h = 0.02 max|i|``, the state is +1 once ``i > h`` and -1 once ``i < -h``, kept
    in between; each change of state counts. 0 if i is zero throughout.
    """
    h = CHATTER_HYSTERESIS * float(np.max(np.abs(i)))
    s = np.where(i > h, 1, np.where(i < -h, -1, 0))
    s = s[s != 0]
    return float(np.count_nonzero(s[1:] != s[:-1])) / float(t[-1] - t[0])


# --- windows ------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Window:
    """Samples of one event's window; ``complete`` if the data reach the window's end."""

    t: np.ndarray
    F: np.ndarray
    F_ref: np.ndarray
    i: np.ndarray
    x: np.ndarray
    t_stop: float
    complete: bool
    ascending: bool = False  #: t in ascending order (the steady window is then a slice)


def _valid(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Cut all arrays to their common length and before the first non-finite sample."""
    arrs = [np.asarray(a, dtype=float).ravel() for a in arrays]
    n = min(a.size for a in arrs)
    finite = np.isfinite(arrs[0][:n])
    for a in arrs[1:]:
        finite &= np.isfinite(a[:n])
    n = n if finite.all() else int(np.argmin(finite))  # the first sample not finite in all
    return tuple(a[:n] for a in arrs)


def window_bounds(event: StepEvent, t_end: float) -> tuple[float, float]:
    """Start and end [s] of an event's window (see the module docstring)."""
    start = event.t0 - event.half_width
    stop = t_end if event.t_next is None else event.t_next - event.half_width
    return start, stop


def sample_period(t: np.ndarray) -> float:
    """The median sample spacing of ``t`` [s] (0 for fewer than two samples)."""
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def finite_sample_period(t: np.ndarray) -> float:
    """:func:`sample_period` of finite times, without np.median's wrapping: the middle
    order statistic of the spacings (odd count) or the mean of the two middle ones (even),
    as np.median takes them (its mean of two values is their sum halved)."""
    d = np.diff(t)
    n = d.size
    if n == 0:
        return 0.0
    h = n // 2
    if n % 2:
        return float(np.partition(d, h)[h])
    part = np.partition(d, (h - 1, h))
    return float((part[h - 1] + part[h]) / 2.0)


def window_mask(t: np.ndarray, event: StepEvent, t_end: float) -> np.ndarray | None:
    """Samples of ``t`` inside the event's window (its ends widened by 1e-6 of a sample
    period), or None if fewer than two fall inside. Shared with ``ehbench.sim.verdict``."""
    start, stop = window_bounds(event, t_end)
    eps = 1e-6 * sample_period(t)
    inside = (t >= start - eps) & (t <= stop + eps)
    return inside if np.count_nonzero(inside) >= 2 else None


def window_slice(t: np.ndarray, dt: float, event: StepEvent, t_end: float) -> slice | None:
    """:func:`window_mask` as a slice, for times ``t`` in ascending order (a trajectory's)
    with ``dt = sample_period(t)``: ``t[s]`` is ``t[window_mask(t, ...)]`` exactly (the
    same comparisons, found by bisection). None if fewer than two samples fall inside."""
    start, stop = window_bounds(event, t_end)
    eps = 1e-6 * dt
    lo = int(np.searchsorted(t, start - eps, side="left"))  # first t >= start - eps
    hi = int(np.searchsorted(t, stop + eps, side="right"))  # first t > stop + eps
    return slice(lo, hi) if hi - lo >= 2 else None


def ascending_times(t: np.ndarray) -> bool:
    """Whether ``t`` is finite and in ascending order (ties allowed): a trajectory's
    times, whose windows are then slices (:func:`window_slice`)."""
    return bool(np.all(np.isfinite(t))) and (t.size < 2 or not bool(np.any(t[1:] < t[:-1])))


def _window(
    t: np.ndarray,
    arrays: tuple[np.ndarray, ...],
    event: StepEvent,
    t_end: float,
    dt: float | None = None,
) -> _Window | None:
    """The event's window, or None if fewer than two samples fall inside it. ``t`` and
    ``arrays`` already cut by :func:`_valid` when ``dt`` (their sample period) is given."""
    if dt is None:
        t, *rest = _valid(t, *arrays)
        arrays = tuple(rest)
        dt = finite_sample_period(t)
    ascending = ascending_times(t)
    if ascending:
        cut = window_slice(t, dt, event, t_end)
    else:  # not a trajectory's times: the mask (same samples, in their order)
        cut = window_mask(t, event, t_end)
    if cut is None:
        return None
    stop = window_bounds(event, t_end)[1]
    complete = bool(t[-1] >= stop - 0.5 * dt)
    F, F_ref, i, x = arrays
    return _Window(t[cut], F[cut], F_ref[cut], i[cut], x[cut], stop, complete, ascending)


def _ss_duration(w: _Window, start: float, ss_window: float | None) -> float:
    if ss_window is None:
        return min(SS_FRACTION * (w.t_stop - start), SS_MAX)
    if not ss_window > 0:
        raise ValueError(f"ss_window: {ss_window!r} is not > 0 [s]")
    return ss_window


def _nan_metrics() -> dict[str, float]:
    return dict.fromkeys(METRIC_KEYS, NAN)


def _transition(w: _Window, event: StepEvent, ss: float) -> np.ndarray:
    """Mask of the transition window: up to min(t0 + 3 half widths, steady window start)."""
    end = min(event.t0 + TRANSITION_HALF_WIDTHS * event.half_width, w.t[-1] - ss)
    return w.t < end


_LEVELS = tuple(dict.fromkeys((*LAG_LEVELS.values(), *RISE_LIMITS)))  #: crossing levels


def _rise_from(crossings: dict[float, tuple[float, int]]) -> float:
    """:func:`rise_time_s` from the first crossings (time, index) of its two levels."""
    (t10, k10), (t90, _) = crossings[RISE_LIMITS[0]], crossings[RISE_LIMITS[1]]
    return NAN if k10 < 0 else t90 - t10


def _window_metrics(w: _Window, event: StepEvent, ss: float) -> dict[str, float]:
    """Every metric of the window, as the functions above compute them (the same numpy
    operations on the same samples, so the same bits), with what several of them share
    computed once: the normalised responses, the steady window and the transition."""
    F_from, F_to, t0 = event.F_from, event.F_to, event.t0
    t, F, F_ref = w.t, w.F, w.F_ref
    if w.ascending:  # the steady window and the transition as slices of the window
        steady = slice(int(np.searchsorted(t, t[-1] - ss, side="left")), None)
        end = min(t0 + TRANSITION_HALF_WIDTHS * event.half_width, t[-1] - ss)
        tr: slice | np.ndarray = slice(0, int(np.searchsorted(t, end, side="left")))
        has_tr = tr.stop > 0
    else:
        steady = t >= t[-1] - ss
        tr = _transition(w, event, ss)
        has_tr = bool(tr.any())
    F_steady = F[steady]
    F_set = float(np.mean(F_steady))
    d = F_to - F_from
    y_F = (F - F_from) / d  # as lag_s and rise_time_s normalise
    y_ref = (F_ref - F_from) / d
    # the first crossings of each level from the start; the rise time's 90 % crossing,
    # searched from its 10 % crossing, is the same sample (y >= 0.9 implies y >= 0.1)
    c_F = {p: _crossing(t, y_F, p) for p in _LEVELS}
    c_ref = {p: _crossing(t, y_ref, p) for p in _LEVELS}
    lags = {k: c_F[p][0] - c_ref[p][0] for k, p in LAG_LEVELS.items()}
    exits = band_exits(F, F_from, F_to, F_set)
    out = {
        **lags,
        "overshoot_pct": overshoot_pct(F, F_from, F_to, F_set),
        "overshoot_target_pct": overshoot_target_pct(F, F_from, F_to),
        "undershoot_pct": undershoot_pct(F, F_from, F_to),
        "peak_time_s": peak_time_s(t, F, F_from, F_to, t0),
        "rise_time_s": _rise_from(c_F),
        "ref_rise_time_s": _rise_from(c_ref),
        "settling_time_s": settling_time_s(t, F, F_from, F_to, F_set, t0),
        "steady_state_error_N": float(np.mean(F_steady - F_to)),
        "max_error_N": max_error_N(F[tr], F_ref[tr]) if has_tr else NAN,
        "iae_transition_Ns": iae_Ns(t[tr], F[tr], F_ref[tr]),
        "oscillates": float(exits >= OSCILLATION_EXITS),
        "band_exits": exits,
        "peak_current_mA": peak_current_mA(w.i),
        "max_travel_mm": max_travel_mm(w.x),
        "iae_Ns": iae_Ns(t, F, F_ref),
        "rms_error_N": rms_error_N(F, F_ref),
        "oscillation_count": oscillation_count(F, F_from, F_to),
        "chatter_rate_hz": chatter_rate_hz(t, w.i),
    }
    return {k: out[k] for k in METRIC_KEYS}


def step_metrics(
    t: np.ndarray,
    F: np.ndarray,
    F_ref: np.ndarray,
    i: np.ndarray,
    x: np.ndarray,
    event: StepEvent,
    t_end: float,
    ss_window: float | None = None,
) -> dict[str, float]:
    """All metrics of one step event, keyed by `METRIC_KEYS`.

    Parameters
    ----------
    t : ndarray
        Sample times [s], uniform.
    F, F_ref : ndarray
        Output force and reference [N].
    i : ndarray
        Applied valve current [A].
    x : ndarray
        Piston position [m].
    event : StepEvent
        The step to score.
    t_end : float
        End of the run [s]; ends the window of an event with ``t_next`` None.
    ss_window : float, optional
        Length of the steady-state window at the end of the step window [s]; by default
        20 % of the step window, at most 0.1 s.

    Returns
    -------
    dict
        One float per key of `METRIC_KEYS`; NaN where it cannot be computed (see the
        module docstring for truncated runs).
    """
    return _step_metrics(_window(t, (F, F_ref, i, x), event, t_end), event, t_end, ss_window)


def _step_metrics(
    w: _Window | None, event: StepEvent, t_end: float, ss_window: float | None
) -> dict[str, float]:
    if w is None:
        return _nan_metrics()
    start = window_bounds(event, t_end)[0]
    out = _window_metrics(w, event, _ss_duration(w, start, ss_window))
    if not w.complete:
        out = {**_nan_metrics(), "rise_time_s": out["rise_time_s"]}
    return out


def _first(events: Iterable[StepEvent], label: str) -> StepEvent | None:
    return next((e for e in events if e.label == label), None)


def run_metrics(
    t: np.ndarray,
    F: np.ndarray,
    F_ref: np.ndarray,
    i: np.ndarray,
    x: np.ndarray,
    events: Iterable[StepEvent],
    t_end: float | None = None,
    ss_window: float | None = None,
) -> dict[str, float]:
    """Metrics of a run: the first "apply" event plain, the first "remove" with ``_down``.

    Every key of `ALL_METRIC_KEYS` is present (NaN for an absent event), so tables have
    fixed columns. ``t_end`` [s] defaults to the last sample time ``t[-1]``; the other
    parameters are as in `step_metrics`.
    """
    events = tuple(events)
    t = np.asarray(t, dtype=float)
    if t_end is None:
        t_end = float(t[-1]) if t.size else NAN
    out: dict[str, float] = {}
    valid: tuple[np.ndarray, ...] | None = None  # the arrays cut once for both events
    for label, suffix in (("apply", ""), ("remove", "_down")):
        event = _first(events, label)
        if event is None:
            m = _nan_metrics()
        else:
            if valid is None:
                valid = _valid(t, F, F_ref, i, x)
                dt = finite_sample_period(valid[0])
            w = _window(valid[0], valid[1:], event, t_end, dt)
            m = _step_metrics(w, event, t_end, ss_window)
        out.update({k + suffix: v for k, v in m.items()})
    return out
