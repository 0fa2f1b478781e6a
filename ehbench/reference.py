"""Force reference trajectories F_d(t) [N] with their analytic time derivatives [N/s].

The paper's reference (Eq 39) is ``F_d = A_F tanh((t - t0)/T)`` with T = 0.02 s. Taken
literally it runs from -A_F to +A_F (`Tanh`). The two-level form of the same shape,
``F0 + (F1 - F0)(1 + tanh((t - t0)/T))/2`` (`SmoothStep`), and its sums (`Pulse`,
`Blocks`) are what a force step between two loads needs. `Sine` and `Chirp` are for
tracking studies, `SineBlocks` (blocks of sine cycles of different amplitudes) for block
loading as fatigue tests run it. Every kind is a frozen dataclass in SI units with

- ``evaluate(t) -> (F_d, dF_d/dt)``: vectorised, derivative analytic (the controller
  feeds it forward);
- ``steps() -> tuple[StepEvent, ...]``: the step changes that `ehbench.sim.metrics` scores;
- ``initial_force() -> float``: F_d at t = 0.

`REFERENCES` maps the spec name of each kind to its class. See ``docs/reference.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import MISSING, dataclass
from typing import Protocol

import numpy as np

from ehbench.core.fields import fld

#: Fraction of a step below which a tanh transition counts as not started / finished:
#: outside t0 +- `transition_half_width` the reference is within 0.1 % of its levels.
SETTLED_FRACTION = 1e-3

LABELS = ("apply", "remove")


# --- validation helpers (messages name the field, the value and what is expected) -------


def _check_finite(name: str, value: float, unit: str) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name}: {value!r} is not finite [{unit}]")


def _check_positive(name: str, value: float, unit: str) -> None:
    _check_finite(name, value, unit)
    if not value > 0:
        raise ValueError(f"{name}: {value!r} is not > 0 [{unit}]")


def _check_fields(obj: object, positive: tuple[str, ...] = ()) -> None:
    """Every scalar field of ``obj`` finite and the ``positive`` ones > 0, in declaration
    order (the unit of each message from the field's declaration)."""
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, tuple):
            continue
        check = _check_positive if f.name in positive else _check_finite
        check(f.name, value, f.metadata["unit"])


def _check_different(name: str, value: float, other_name: str, other: float) -> None:
    if value == other:
        raise ValueError(f"{name}: {value!r} equals {other_name}; a step needs two levels [N]")


def _check_after(name: str, value: float, other_name: str, other: float) -> None:
    if not value > other:
        raise ValueError(f"{name}: {value!r} is not > {other_name} = {other!r} [s]")


# --- the shape shared by all step kinds -------------------------------------------------


def _tanh_step(t: np.ndarray, t0: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit smooth step s = (1 + tanh((t - t0)/T))/2 [-] and ds/dt [1/s]."""
    th = np.tanh((t - t0) / T)
    return 0.5 * (1.0 + th), 0.5 * (1.0 - th * th) / T


def rise_time_of_reference(T: float) -> float:
    """10-90 % rise time of the two-level tanh step [s].

    The unit step s = (1 + tanh(u))/2 reaches 10 % and 90 % at u = -+atanh(0.8), so the
    rise takes ``2 atanh(0.8) T`` (43.9 ms at T = 0.02 s). A controller cannot be judged
    faster than its reference.

    Parameters
    ----------
    T : float
        Time constant of the tanh [s], > 0.
    """
    _check_positive("T", T, "s")
    return 2.0 * math.atanh(0.8) * T


def transition_half_width(T: float) -> float:
    """Half width of a tanh transition [s].

    Outside ``t0 +- transition_half_width(T)`` the reference is within `SETTLED_FRACTION`
    of the step from its levels: T atanh(1 - 2 SETTLED_FRACTION), about 3.45 T.
    """
    _check_positive("T", T, "s")
    return T * math.atanh(1.0 - 2.0 * SETTLED_FRACTION)


@dataclass(frozen=True)
class StepEvent:
    """One step change of a reference, as scored by `ehbench.sim.metrics`.

    Parameters
    ----------
    t0 : float
        Centre time of the step [s].
    F_from : float
        Level before the step [N].
    F_to : float
        Level after the step [N].
    label : str
        ``"apply"`` (application of a load) or ``"remove"`` (the step back).
    t_next : float or None
        Centre time of the next change [s], or None if the level holds to the end of run.
    half_width : float
        Half width of the transition [s] (see `transition_half_width`); the metrics window
        runs from ``t0 - half_width`` to ``t_next - half_width`` (or the end of run), so it
        starts before this step moves and ends before the next one does. 0 by default.
    """

    t0: float
    F_from: float
    F_to: float
    label: str
    t_next: float | None = None
    half_width: float = 0.0

    def __post_init__(self) -> None:
        if self.label not in LABELS:
            raise ValueError(f"label: {self.label!r} is not one of {LABELS}")
        _check_different("F_to", self.F_to, "F_from", self.F_from)
        if self.t_next is not None:
            _check_after("t_next", self.t_next, "t0", self.t0)
        if self.half_width < 0:
            raise ValueError(f"half_width: {self.half_width!r} is not >= 0 [s]")

    @property
    def size(self) -> float:
        """Signed step size F_to - F_from [N]."""
        return self.F_to - self.F_from

    @property
    def direction(self) -> str:
        """``"up"`` if the force increases through the step, else ``"down"``."""
        return "up" if self.F_to > self.F_from else "down"


class Reference(Protocol):
    """What the closed loop and the metrics need from a reference."""

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def steps(self) -> tuple[StepEvent, ...]: ...

    def initial_force(self) -> float: ...


class _Kind:
    """What every kind shares: no step events unless it has some, F_d at t = 0."""

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def steps(self) -> tuple[StepEvent, ...]:
        """No step events: score the kind with the tracking metrics."""
        return ()

    def initial_force(self) -> float:
        """F_d at t = 0 [N]."""
        return float(self.evaluate(np.zeros(1))[0][0])


@dataclass(frozen=True)
class SmoothStep(_Kind):
    """Two-level smooth step F0 + (F1 - F0)(1 + tanh((t - t0)/T))/2.

    Parameters
    ----------
    F0 : float
        Level before the step [N].
    F1 : float
        Level after the step [N], != F0.
    t0 : float
        Centre time of the step [s].
    T : float
        Time constant of the tanh [s], > 0 (the paper uses 0.02 s).
    """

    F0: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    F1: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    t0: float = fld(MISSING, "s", plausible=(0.0, 3600.0), shown="s")
    T: float = fld(MISSING, "s", plausible=(1e-4, 10.0), shown="ms")

    def __post_init__(self) -> None:
        _check_fields(self, positive=("T",))
        _check_different("F1", self.F1, "F0", self.F0)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return F_d [N] and dF_d/dt [N/s] at times ``t`` [s]."""
        s, ds = _tanh_step(np.asarray(t, dtype=float), self.t0, self.T)
        dF = self.F1 - self.F0
        return self.F0 + dF * s, dF * ds

    def steps(self) -> tuple[StepEvent, ...]:
        """The single application of the step."""
        hw = transition_half_width(self.T)
        return (StepEvent(self.t0, self.F0, self.F1, "apply", None, hw),)


@dataclass(frozen=True)
class Tanh(_Kind):
    """Eq (39) of the paper taken literally: offset + A_F tanh((t - t0)/T).

    It runs from offset - A_F to offset + A_F; its one step event goes between these.

    Parameters
    ----------
    A_F : float
        Amplitude [N], != 0 (a negative value steps down).
    t0 : float
        Centre time of the step [s].
    T : float
        Time constant of the tanh [s], > 0.
    offset : float
        Mean level [N], 0 by default.
    """

    A_F: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    t0: float = fld(MISSING, "s", plausible=(0.0, 3600.0), shown="s")
    T: float = fld(MISSING, "s", plausible=(1e-4, 10.0), shown="ms")
    offset: float = fld(0.0, "N", plausible=(-5e4, 5e4), shown="kN")

    def __post_init__(self) -> None:
        _check_fields(self, positive=("T",))
        if self.A_F == 0:
            raise ValueError(f"A_F: {self.A_F!r} is not != 0 [N]")

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return F_d [N] and dF_d/dt [N/s] at times ``t`` [s]."""
        s, ds = _tanh_step(np.asarray(t, dtype=float), self.t0, self.T)
        # offset + A tanh(u) = (offset - A) + 2A s
        return self.offset - self.A_F + 2.0 * self.A_F * s, 2.0 * self.A_F * ds

    def steps(self) -> tuple[StepEvent, ...]:
        """The single application, from offset - A_F to offset + A_F."""
        lo, hi = self.offset - self.A_F, self.offset + self.A_F
        return (StepEvent(self.t0, lo, hi, "apply", None, transition_half_width(self.T)),)


@dataclass(frozen=True)
class Pulse(_Kind):
    """Smooth step F0 -> F1 at t_on and back to F0 at t_off (sum of two smooth steps).

    Parameters
    ----------
    F0 : float
        Base level [N].
    F1 : float
        Pulse level [N], != F0.
    t_on : float
        Centre time of the application [s].
    t_off : float
        Centre time of the removal [s], > t_on.
    T : float
        Time constant of both tanh steps [s], > 0.
    """

    F0: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    F1: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    t_on: float = fld(MISSING, "s", plausible=(0.0, 3600.0), shown="s")
    t_off: float = fld(MISSING, "s", plausible=(0.0, 3600.0), shown="s")
    T: float = fld(MISSING, "s", plausible=(1e-4, 10.0), shown="ms")

    def __post_init__(self) -> None:
        _check_fields(self, positive=("T",))
        _check_different("F1", self.F1, "F0", self.F0)
        _check_after("t_off", self.t_off, "t_on", self.t_on)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return F_d [N] and dF_d/dt [N/s] at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        s_on, ds_on = _tanh_step(t, self.t_on, self.T)
        s_off, ds_off = _tanh_step(t, self.t_off, self.T)
        dF = self.F1 - self.F0
        return self.F0 + dF * (s_on - s_off), dF * (ds_on - ds_off)

    def steps(self) -> tuple[StepEvent, ...]:
        """Application at t_on, removal at t_off."""
        hw = transition_half_width(self.T)
        return (
            StepEvent(self.t_on, self.F0, self.F1, "apply", self.t_off, hw),
            StepEvent(self.t_off, self.F1, self.F0, "remove", None, hw),
        )


@dataclass(frozen=True)
class Sine(_Kind):
    """offset + amplitude sin(2 pi frequency (t - t0) + phase) from t0 on.

    Before t0 it holds offset + amplitude sin(phase) with zero derivative, so F_d is
    continuous at t0 (its derivative jumps unless phase = +-pi/2).

    Parameters
    ----------
    offset : float
        Mean level [N].
    amplitude : float
        Amplitude [N].
    frequency : float
        Frequency [Hz], > 0.
    phase : float
        Phase at t0 [rad], 0 by default.
    t0 : float
        Start time [s], 0 by default.
    """

    offset: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    amplitude: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    frequency: float = fld(MISSING, "Hz", plausible=(1e-3, 1e3), shown="Hz")
    phase: float = fld(0.0, "rad")
    t0: float = fld(0.0, "s", plausible=(0.0, 3600.0), shown="s")

    def __post_init__(self) -> None:
        _check_fields(self, positive=("frequency",))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return F_d [N] and dF_d/dt [N/s] at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        w = 2.0 * np.pi * self.frequency
        arg = w * np.maximum(t - self.t0, 0.0) + self.phase
        dF = np.where(t >= self.t0, self.amplitude * w * np.cos(arg), 0.0)
        return self.offset + self.amplitude * np.sin(arg), dF


@dataclass(frozen=True)
class Chirp(_Kind):
    """Linear-frequency sweep f0 -> f1 over ``duration`` from t0, about ``offset``.

    F_d = offset + amplitude sin(phi(tau)), tau = t - t0, with
    phi = 2 pi (f0 tau + (f1 - f0) tau^2 / (2 duration)), starting at phase 0 so F_d is
    continuous at t0. Before t0 it is ``offset``; after t0 + duration it holds the end
    value offset + amplitude sin(phi(duration)) (continuous, zero derivative).

    Parameters
    ----------
    offset : float
        Mean level [N].
    amplitude : float
        Amplitude [N].
    f0 : float
        Instantaneous frequency at t0 [Hz], > 0.
    f1 : float
        Instantaneous frequency at t0 + duration [Hz], > 0.
    t0 : float
        Start time [s].
    duration : float
        Sweep duration [s], > 0.
    """

    offset: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    amplitude: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    f0: float = fld(MISSING, "Hz", plausible=(1e-3, 1e3), shown="Hz")
    f1: float = fld(MISSING, "Hz", plausible=(1e-3, 1e3), shown="Hz")
    t0: float = fld(MISSING, "s", plausible=(0.0, 3600.0), shown="s")
    duration: float = fld(MISSING, "s", plausible=(1e-3, 3600.0), shown="s")

    def __post_init__(self) -> None:
        _check_fields(self, positive=("f0", "f1", "duration"))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return F_d [N] and dF_d/dt [N/s] at times ``t`` [s]."""
        tau = np.asarray(t, dtype=float) - self.t0
        tc = np.clip(tau, 0.0, self.duration)
        rate = (self.f1 - self.f0) / self.duration
        phi = 2.0 * np.pi * (self.f0 * tc + 0.5 * rate * tc * tc)
        active = (tau >= 0.0) & (tau <= self.duration)
        dphi = 2.0 * np.pi * (self.f0 + rate * tc)
        dF = np.where(active, self.amplitude * np.cos(phi) * dphi, 0.0)
        return self.offset + self.amplitude * np.sin(phi), dF


@dataclass(frozen=True)
class Blocks(_Kind):
    """Piecewise-constant levels joined by smooth tanh steps of time constant T.

    Starts at levels[0]; at times[j] a smooth step to levels[j + 1]. Events alternate
    apply / remove, starting with apply.

    Parameters
    ----------
    levels : tuple of float
        Force levels [N], at least two, consecutive ones different.
    times : tuple of float
        Centre times of the changes [s], strictly increasing, len(levels) - 1 of them.
    T : float
        Time constant of every tanh step [s], > 0.
    """

    levels: tuple[float, ...] = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    times: tuple[float, ...] = fld(MISSING, "s", plausible=(0.0, 3600.0), shown="s")
    T: float = fld(MISSING, "s", plausible=(1e-4, 10.0), shown="ms")

    def __post_init__(self) -> None:
        # Accept lists from spec parsing but store tuples, so the dataclass stays hashable.
        object.__setattr__(self, "levels", tuple(float(v) for v in self.levels))
        object.__setattr__(self, "times", tuple(float(v) for v in self.times))
        _check_positive("T", self.T, "s")
        _check_blocks(self.levels, self.times)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return F_d [N] and dF_d/dt [N/s] at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        F = np.full(t.shape, self.levels[0])
        dF = np.zeros(t.shape)
        for j, tj in enumerate(self.times):
            s, ds = _tanh_step(t, tj, self.T)
            jump = self.levels[j + 1] - self.levels[j]
            F, dF = F + jump * s, dF + jump * ds
        return F, dF

    def steps(self) -> tuple[StepEvent, ...]:
        """One event per change, alternately apply and remove."""
        hw = transition_half_width(self.T)
        nxt = (*self.times[1:], None)
        return tuple(
            StepEvent(tj, self.levels[j], self.levels[j + 1], LABELS[j % 2], nxt[j], hw)
            for j, tj in enumerate(self.times)
        )


def _check_blocks(levels: tuple[float, ...], times: tuple[float, ...]) -> None:
    if len(levels) < 2:
        raise ValueError(f"levels: {levels!r} has {len(levels)} entries, expected >= 2 [N]")
    if len(times) != len(levels) - 1:
        raise ValueError(
            f"times: {times!r} has {len(times)} entries, expected len(levels) - 1 = "
            f"{len(levels) - 1} [s]"
        )
    for j, v in enumerate(levels):
        _check_finite(f"levels[{j}]", v, "N")
    for j, v in enumerate(times):
        _check_finite(f"times[{j}]", v, "s")
    for j in range(1, len(times)):
        _check_after(f"times[{j}]", times[j], f"times[{j - 1}]", times[j - 1])
    for j in range(1, len(levels)):
        _check_different(f"levels[{j}]", levels[j], f"levels[{j - 1}]", levels[j - 1])


@dataclass(frozen=True)
class SineBlocks(_Kind):
    """Block loading: blocks of whole sine cycles of one frequency, one amplitude per block.

    ``offset + amplitudes[j] sin(2 pi frequency (t - t0))`` over block j, which holds
    ``cycles[j]`` whole cycles; the blocks follow each other from t0 without a gap. The
    amplitude changes where the sine crosses its mean, so F_d is continuous (its derivative
    jumps). Before t0 and after the last block F_d holds ``offset``.

    Parameters
    ----------
    offset : float
        Mean level [N].
    amplitudes : tuple of float
        Amplitude of each block [N], at least one.
    cycles : tuple of int
        Whole cycles of each block [-], >= 1, one per amplitude.
    frequency : float
        Frequency [Hz], > 0.
    t0 : float
        Start of the first block [s], 0 by default.
    """

    offset: float = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    amplitudes: tuple[float, ...] = fld(MISSING, "N", plausible=(-5e4, 5e4), shown="kN")
    cycles: tuple[int, ...] = fld(MISSING, "")
    frequency: float = fld(MISSING, "Hz", plausible=(1e-3, 1e3), shown="Hz")
    t0: float = fld(0.0, "s", plausible=(0.0, 3600.0), shown="s")

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitudes", tuple(float(v) for v in self.amplitudes))
        _check_fields(self, positive=("frequency",))
        if not self.amplitudes:
            raise ValueError("amplitudes: () has 0 entries, expected >= 1 [N]")
        if len(self.cycles) != len(self.amplitudes):
            raise ValueError(
                f"cycles: {self.cycles!r} has {len(self.cycles)} entries, expected "
                f"len(amplitudes) = {len(self.amplitudes)} [-]"
            )
        for j, n in enumerate(self.cycles):
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ValueError(f"cycles[{j}]: {n!r} is not a whole number >= 1 [-]")
        for j, v in enumerate(self.amplitudes):
            _check_finite(f"amplitudes[{j}]", v, "N")

    def block_starts(self) -> tuple[float, ...]:
        """Start time of each block and the end of the last one [s] (len(cycles) + 1)."""
        edges = np.concatenate([[0.0], np.cumsum(self.cycles)]) / self.frequency + self.t0
        return tuple(float(v) for v in edges)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return F_d [N] and dF_d/dt [N/s] at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        w = 2.0 * np.pi * self.frequency
        edges = np.asarray(self.block_starts())
        amp = np.zeros(t.shape)
        for j, a in enumerate(self.amplitudes):
            amp = np.where((t >= edges[j]) & (t < edges[j + 1]), a, amp)
        arg = w * (t - self.t0)
        return self.offset + amp * np.sin(arg), amp * w * np.cos(arg)


REFERENCES: dict[str, type] = {
    "smooth_step": SmoothStep,
    "tanh": Tanh,
    "pulse": Pulse,
    "sine": Sine,
    "chirp": Chirp,
    "blocks": Blocks,
    "sine_blocks": SineBlocks,
}
