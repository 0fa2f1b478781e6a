"""PID force controller on the measured pressure force (the paper's "well-tuned PID").

    e = F_d - F_m,    F_m = A_b p_b - A_t p_t   (measured pressures, as the NLC)
    i_v = sat(Kp e + I + D) + i_v,off,           |sat(u)| <= i_rated

- Derivative on the error (the reference is smooth), through a first-order low-pass of time
  constant ``tau_d``, discretised by backward Euler:
  ``D[k] = tau_d/(tau_d + Ts) D[k-1] + Kd/(tau_d + Ts) (e[k] - e[k-1])``;
  the first sample takes e[-1] = e[0], so there is no derivative kick at the start.
- Integral by forward Euler, ``I[k+1] = I[k] + Ki Ts e[k]``, with anti-windup by clamping
  (conditional integration): the integral is frozen on a sample where the unsaturated
  output is beyond the limit and the error would drive it further out.
- Output saturated at the model's ``i_rated``; the model's current offset i_v,off is added
  after the saturation, as in the NLC.

Gains are SI: Kp [A/N], Ki [A/(N s)], Kd [A s/N]. The defaults are the SIMC PI of
``ehbench tune experiments/comparison.yaml --controller pid --rule simc`` for the ``paper``
rig preset (Skogestad 2003, from the plant measured on the rig: k' by a closed-loop step
test, theta = Pu/4 by an ultimate-gain test, tau_c the first multiple of theta meeting
gain margin 2 and a delay margin of one sample; see :mod:`ehbench.tune.rules`,
``docs/controllers.md`` and the record ``experiments/tuning/pid_simc.yaml``). ``make tune``
rewrites them (and the other rules' records); ``tests/test_tune.py`` checks that a fresh
tune still gives them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ehbench.control.model import M_AB, M_AT, M_IOFF, M_IRATED, N_MODEL, PlantModel, pack_model
from ehbench.core.fields import check_bounds, fld
from ehbench.rig.signals import Y_FD, Y_PB, Y_PT, Y_TS

# packed parameters after the model head
C_KP, C_KI, C_KD, C_TAUD = range(N_MODEL, N_MODEL + 4)
# controller state: integral [A], previous error [N], derivative term [A], started flag
S_INT, S_EPREV, S_D, S_STARTED = range(4)
N_STATE = 4


@dataclass(frozen=True)
class PIDParams:
    """PID on the pressure-force error with filtered derivative and clamping anti-windup."""

    Kp: float = fld(
        2.1957375263763054e-06,
        "A/N",
        "proportional gain",
        lo=0.0,
        plausible=(0.0, 1e-4),
        shown="mA/kN",
    )
    Ki: float = fld(
        0.00010077412198374572,
        "A/(N*s)",
        "integral gain",
        lo=0.0,
        plausible=(0.0, 0.1),
        shown="mA/(kN*s)",
    )
    Kd: float = fld(
        0.0,
        "A*s/N",
        "derivative gain",
        lo=0.0,
        plausible=(0.0, 1e-6),
        shown="mA*ms/kN",
    )
    tau_d: float = fld(
        1e-3,
        "s",
        "time constant of the derivative low-pass (0: none)",
        lo=0.0,
        plausible=(0.0, 0.1),
        shown="ms",
    )
    model: PlantModel = PlantModel()

    def __post_init__(self) -> None:
        check_bounds(self)


def pack(params: PIDParams, ctx: object = None) -> np.ndarray:
    """Packed vector: the model values (areas, i_off, i_rated are read), then Kp, Ki, Kd,
    tau_d."""
    p = params
    return np.array([*pack_model(p.model), p.Kp, p.Ki, p.Kd, p.tau_d], dtype=np.float64)


def initial_state(params: object = None, ctx: object = None) -> np.ndarray:
    """Integral, previous error and derivative zero; not yet started."""
    return np.zeros(N_STATE)


@njit(cache=True)
def step(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """One sample of the PID: returns the commanded current [A] and advances ``cs``."""
    ts = y[Y_TS]
    e = y[Y_FD] - (cp[M_AB] * y[Y_PB] - cp[M_AT] * y[Y_PT])
    if cs[S_STARTED] == 0.0:
        cs[S_EPREV] = e
        cs[S_STARTED] = 1.0
    tau = cp[C_TAUD]
    cs[S_D] = (tau * cs[S_D] + cp[C_KD] * (e - cs[S_EPREV])) / (tau + ts)
    cs[S_EPREV] = e
    u = cp[C_KP] * e + cs[S_INT] + cs[S_D]
    lim = cp[M_IRATED]
    u_sat = min(max(u, -lim), lim)
    if not ((u > lim and e > 0.0) or (u < -lim and e < 0.0)):
        cs[S_INT] += cp[C_KI] * ts * e
    return u_sat + cp[M_IOFF]
