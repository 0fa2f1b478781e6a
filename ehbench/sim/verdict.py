"""The closed-loop verdict of a run: one word for what the loop did, beside its metrics.

:func:`run_verdict` classifies a simulated run as one of

``unstable``
    the run stopped early (its status is ``unstable: ...``: a non-finite state, a pressure
    outside its range, the piston at an end stop).
``limit_cycle``
    a sustained oscillation over the last part of a hold: over the *steady window* of any
    step event (the window the metrics average the settled level over: the last
    ``min(SS_FRACTION x window, SS_MAX)`` of the event's window, ``ehbench.sim.metrics``),
    the peak-to-peak of the force F exceeds ``LC_PEAK_TO_PEAK`` (2 %) of the step
    ``|F_to - F_from|`` **and** F crosses its mean over that window at least
    ``LC_MIN_CROSSINGS`` (4) times (about two full periods: a sine crosses its mean 4 times
    in 2.25 periods), a crossing counted only when F goes from beyond one side of the band
    ``mean +- LC_HYSTERESIS x step`` (0.5 % of the step) to beyond the other. A slow
    drift or a single overshoot crosses the mean once or twice and is no limit cycle;
    noise or a ring that has decayed to within the band crosses nothing.
``saturated``
    the applied valve current ``|i|`` is at its limit, ``|i| >= (1 - SAT_TOLERANCE)
    i_rated`` with the rig valve's rated current ``i_rated`` and ``SAT_TOLERANCE`` = 0.5 %,
    for more than ``SAT_FRACTION`` (5 %) of the samples of a *transition* of any step event
    (its window before the steady window).
``ok``
    none of these.

When several hold, the first in the order unstable > limit_cycle > saturated > ok is
given. An unstable run has no complete windows to judge, so nothing else can be said of
it. A limit cycle is a defect of the hold itself: the loop never settles, whatever the
transition did (a loop that cycles at the current limit is also saturated, and the limit
cycle is what it does in the end). A saturated transition is a transient limitation from
which the loop may still settle cleanly, so it comes after. The runner gives ``error`` to
a case that raised (no trajectory).

The thresholds are fixed here and in ``docs/results-format.md`` (the verdict section),
independently of what they do to any claim.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ehbench.sim.metrics import (
    SS_FRACTION,
    SS_MAX,
    ascending_times,
    finite_sample_period,
    window_bounds,
    window_mask,
    window_slice,
)
from ehbench.sim.trajectory import Trajectory

if TYPE_CHECKING:  # the store imports VERDICTS from here; it needs no Case (rig, control)
    from ehbench.reference import StepEvent
    from ehbench.sim.case import Case

OK = "ok"
LIMIT_CYCLE = "limit_cycle"
SATURATED = "saturated"
UNSTABLE = "unstable"
ERROR = "error"
#: Every verdict, in order of precedence (``error``: the case raised, set by the runner).
VERDICTS: tuple[str, ...] = (OK, LIMIT_CYCLE, SATURATED, UNSTABLE, ERROR)

LC_PEAK_TO_PEAK = 0.02  #: limit cycle: peak-to-peak of F over a steady window > 2 % of the step
LC_HYSTERESIS = 0.005  #: half-width of the band about the mean, fraction of the step [-]
LC_MIN_CROSSINGS = 4  #: crossings of the mean (with hysteresis): about two periods [-]
SAT_TOLERANCE = 0.005  #: |i| within 0.5 % of i_rated counts as at the limit [-]
SAT_FRACTION = 0.05  #: saturated: at the limit for more than 5 % of a transition [-]


def planned_end(traj: Trajectory) -> float:
    """End time of the run as planned [s]: ``t[0] + (n_planned - 1) Ts``.

    A run stopped early must not look complete to the last event's window.
    """
    t = traj["t"]
    ts = t[1] - t[0] if t.size > 1 else 0.0
    return (t[0] if t.size else 0.0) + (traj.n_planned - 1) * ts


def mean_crossings(y: np.ndarray, hysteresis: float) -> int:
    """Crossings of its mean by y, with hysteresis [-].

    A crossing is counted each time y, having last been beyond one side of the band
    ``mean +- hysteresis``, gets beyond the other side; samples inside the band keep the
    side they came from.
    """
    d = y - np.mean(y)
    s = np.where(d > hysteresis, 1, np.where(d < -hysteresis, -1, 0))
    s = s[s != 0]
    return int(np.count_nonzero(s[1:] != s[:-1]))


def cycles(F: np.ndarray, step: float) -> bool:
    """Whether F over a steady window is a sustained oscillation (see the module doc).

    Parameters
    ----------
    F : ndarray
        Force over the steady window [N].
    step : float
        Step size ``|F_to - F_from|`` [N].
    """
    if F.size < 2 or not step > 0 or not np.ptp(F) > LC_PEAK_TO_PEAK * step:
        return False
    return mean_crossings(F, LC_HYSTERESIS * step) >= LC_MIN_CROSSINGS


def saturated_fraction(i: np.ndarray, i_rated: float) -> float:
    """Fraction of the samples with ``|i| >= (1 - SAT_TOLERANCE) i_rated`` [-] (0 if none).

    Parameters
    ----------
    i : ndarray
        Applied valve current over a transition [A].
    i_rated : float
        The valve's rated current, where its input saturates [A].
    """
    if i.size == 0:
        return 0.0
    return float(np.count_nonzero(np.abs(i) >= (1.0 - SAT_TOLERANCE) * i_rated)) / i.size


def event_parts(
    t: np.ndarray, event: StepEvent, t_end: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """Boolean masks over ``t`` of an event's transition and steady window.

    The window is that of the metrics (``ehbench.sim.metrics.window_mask``); its steady
    window is its last ``min(SS_FRACTION (stop - start), SS_MAX)`` seconds before the last
    sample inside, the transition the samples before. None if fewer than two samples fall inside.
    """
    inside = window_mask(t, event, t_end)
    if inside is None:
        return None
    start, stop = window_bounds(event, t_end)
    t_last = float(t[inside][-1])
    steady = inside & (t >= t_last - min(SS_FRACTION * (stop - start), SS_MAX))
    return inside & ~steady, steady


def _event_slices(
    t: np.ndarray, dt: float, event: StepEvent, t_end: float
) -> tuple[slice, slice] | None:
    """:func:`event_parts` as slices of ``t`` in ascending order (``dt = sample_period(t)``):
    the same samples, the steady window a suffix of the window, the transition the rest."""
    inside = window_slice(t, dt, event, t_end)
    if inside is None:
        return None
    start, stop = window_bounds(event, t_end)
    t_last = float(t[inside.stop - 1])
    cut = int(np.searchsorted(t, t_last - min(SS_FRACTION * (stop - start), SS_MAX), "left"))
    cut = min(max(cut, inside.start), inside.stop)
    return slice(inside.start, cut), slice(cut, inside.stop)


def run_verdict(traj: Trajectory, case: Case) -> str:
    """The closed-loop verdict of a run: ``ok``, ``limit_cycle``, ``saturated`` or
    ``unstable`` (definitions and precedence in the module docstring).

    Parameters
    ----------
    traj : Trajectory
        The simulated run; its channels t [s], F [N] and i [A] and its step events are read.
    case : Case
        The case it ran; its rig's ``valve.i_rated`` [A] is the current limit.

    Returns
    -------
    str
        One of ``VERDICTS`` but ``error``.
    """
    if not traj.ok:
        return UNSTABLE
    t, F, i = traj["t"], traj["F"], traj["i"]
    t_end = planned_end(traj)
    if ascending_times(t):  # a trajectory's times: the windows are slices
        dt = finite_sample_period(t)
        parts = [(e, _event_slices(t, dt, e, t_end)) for e in traj.events]
    else:
        parts = [(e, event_parts(t, e, t_end)) for e in traj.events]
    parts = [(e, p) for e, p in parts if p is not None]
    # a contiguous copy of the steady window, as a mask would give (the mean sums the same)
    if any(
        cycles(np.ascontiguousarray(F[steady]), abs(e.F_to - e.F_from)) for e, (_, steady) in parts
    ):
        return LIMIT_CYCLE
    i_rated = case.rig.valve.i_rated
    if any(saturated_fraction(i[tr], i_rated) > SAT_FRACTION for _, (tr, _) in parts):
        return SATURATED
    return OK
