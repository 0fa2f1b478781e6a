"""PI position controller on the filtered LVDT position, for the identification experiments.

    e = x_d - x_m,    i_v = k_p e + k_i int(e) dt + k_ff dx_d/dt,    |i_v| <= i_max

``x_m`` is the rig's 30 Hz-filtered LVDT position (signal ``Y_X``). The controller reads its
*position* reference from the reference slots of the signal vector: ``Y_FD`` carries x_d [m]
and ``Y_DFD`` carries dx_d/dt [m/s]. Those slots are named after the force references
because every other controller tracks a force; a position controller reads them in metres.

Two ways to give it a position reference:

- :class:`PositionChirp` (this module): a linear sine sweep with its fields in metres, used by
  :mod:`ehbench.identify`;
- in a YAML spec, any kind of :data:`ehbench.reference.REFERENCES` (for example ``chirp``)
  whose values are then *read as metres*: give them as bare SI numbers
  (``amplitude: 0.0015``), since those kinds declare their fields in newtons.

The integrator is frozen while the output is saturated and the error would drive it further
(conditional integration), so a saturated start does not wind it up.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass

import numpy as np
from numba import njit

from ehbench.core.fields import check_bounds, fld
from ehbench.reference import Chirp, StepEvent
from ehbench.rig.signals import Y_DFD, Y_FD, Y_TS, Y_X

# packed parameter vector
(C_KP, C_KI, C_KFF, C_IMAX) = range(4)
N_PARAM = 4
# controller state: the integral term [A]
(S_INT,) = range(1)
N_STATE = 1


@dataclass(frozen=True)
class PositionPIParams:
    """PI position controller with velocity feed-forward (kind ``position_pi``)."""

    kp: float = fld(
        2.0,
        "A/m",
        "proportional gain (2 mA per mm of error)",
        lo=0.0,
        plausible=(0.0, 100.0),
        shown="mA/mm",
    )
    ki: float = fld(
        10.0, "A/(m*s)", "integral gain", lo=0.0, plausible=(0.0, 1e4), shown="mA/(mm*s)"
    )
    kff: float = fld(
        0.0,
        "A*s/m",
        "feed-forward of the reference velocity dx_d/dt",
        lo=0.0,
        plausible=(0.0, 10.0),
        shown="mA*s/mm",
    )
    i_max: float = fld(0.05, "A", "output limit (the valve's rated current)", lo=0.0,
                       lo_open=True, plausible=(1e-3, 1.0), shown="mA")  # fmt: skip

    def __post_init__(self) -> None:
        check_bounds(self)


def pack(params: PositionPIParams, ctx: object = None) -> np.ndarray:
    """Packed parameter vector (kp, ki, kff, i_max)."""
    return np.array([params.kp, params.ki, params.kff, params.i_max], dtype=np.float64)


def initial_state(params: object = None, ctx: object = None) -> np.ndarray:
    """The integral term starts at zero [A]."""
    return np.zeros(N_STATE)


@njit(cache=True)
def step(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """One sample: the commanded current [A]; y[Y_FD] is x_d [m], y[Y_DFD] is dx_d/dt [m/s]."""
    e = y[Y_FD] - y[Y_X]
    lim = cp[C_IMAX]
    u = cp[C_KP] * e + cs[S_INT] + cp[C_KFF] * y[Y_DFD]
    saturated = (u >= lim and e > 0.0) or (u <= -lim and e < 0.0)
    if not saturated:
        cs[S_INT] += cp[C_KI] * e * y[Y_TS]
    return min(max(u, -lim), lim)


@dataclass(frozen=True)
class PositionChirp:
    """Position reference: offset + amplitude sin(phi(t - t0)), a linear sweep f0 -> f1.

    The same sweep as :class:`ehbench.reference.Chirp` with its fields in metres: it holds
    ``offset`` before t0 and the end value after t0 + duration.

    Parameters
    ----------
    offset : float
        Mean position [m].
    amplitude : float
        Amplitude [m].
    f0, f1 : float
        Instantaneous frequency at the start and at the end of the sweep [Hz], > 0.
    t0 : float
        Start of the sweep [s].
    duration : float
        Sweep duration [s], > 0.
    """

    offset: float = fld(MISSING, "m", plausible=(-0.5, 0.5), shown="mm")
    amplitude: float = fld(MISSING, "m", plausible=(-0.5, 0.5), shown="mm")
    f0: float = fld(MISSING, "Hz", plausible=(1e-3, 1e3), shown="Hz")
    f1: float = fld(MISSING, "Hz", plausible=(1e-3, 1e3), shown="Hz")
    t0: float = fld(MISSING, "s", plausible=(0.0, 3600.0), shown="s")
    duration: float = fld(MISSING, "s", plausible=(1e-3, 3600.0), shown="s")

    def __post_init__(self) -> None:
        self._sweep()  # the same checks as the force chirp

    def _sweep(self) -> Chirp:
        return Chirp(self.offset, self.amplitude, self.f0, self.f1, self.t0, self.duration)

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return x_d [m] and dx_d/dt [m/s] at times ``t`` [s]."""
        return self._sweep().evaluate(t)

    def steps(self) -> tuple[StepEvent, ...]:
        """No step events."""
        return ()

    def initial_force(self) -> float:
        """x_d at t = 0 [m] (the name is the reference protocol's)."""
        return float(self.evaluate(np.zeros(1))[0][0])
