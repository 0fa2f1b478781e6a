"""Near IO linearising controller of the load force, Eqs (23)-(26) of the paper.

The load force is what the specimen feels, F_L = F_p - F_f - m_p (g + a_p) (Eq 23, tensile
positive; a_p the piston acceleration). Its derivative, with Eq (15),

    dF_L/dt = f_F + g_F i_v - dF_f/dt - m_p da_p/dt                                 (24)

and the law that makes de_L/dt + k_l e_L = 0 (Eq 26, e_L = F_L - F_L,d) is

    i_v = (dF_L,d/dt - k_l e_L - f_F + dF_f/dt + m_p da_p/dt) / g_F(sgn i_v) + i_v,off

Derived from Eqs (23)-(24): the printed Eqs (24)-(25) lose a dot on the inertia term (the
derivative of m_p a_p is m_p da_p/dt, the jerk, as the text after Eq (25) says), and
Eq (25) prints minus signs on the friction and inertia terms where solving Eq (24) gives
plus signs. f_F and g_F are the NLC's Eqs (16)-(17) from the controller's model, with the
previous-sample sign rule. The reference F_d is the desired load force F_L,d.

Feedback: the load cell F_L,m (signal ``Y_FL``), the chamber pressures, the filtered LVDT
position and velocity. The estimates, all from the controller's model:

- friction: smooth F_f(v) = c_v v + F_c tanh(v / v_eps), so dF_f/dt = F_f'(v) a_hat;
- acceleration a_hat, one of (``accel``):

  - ``"lvdt"`` (default): the backward difference of the measured velocity (itself the
    difference of the 30 Hz-filtered LVDT), through a first-order low-pass of time constant
    ``tau_f``;
  - ``"newton"``: Newton's law with the measured forces,
    a_hat = (F_m - F_L,m - F_f(v_m)) / m_p - g, algebraic and without the filter lag, but
    any error of the friction estimate enters a_hat directly: near v = 0 the true friction
    (sharper than the estimate) makes a_hat wrong by up to F_c/m_p, and F_f'(v) ~ F_c/v_eps
    multiplies it. On the paper rig this sustains a +-30 N limit cycle of the load force
    in the hold (v_eps = 5 mm/s; +-87 N at 1 mm/s), where ``"lvdt"`` holds within 7 N;

- jerk: the backward difference of a_hat through the same low-pass (backward Euler).

Both estimates start at zero (the first sample only stores the signals).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ehbench.control.model import (
    M_AB,
    M_AT,
    M_CVISC,
    M_FC,
    M_MP,
    N_MODEL,
    PlantModel,
    pack_model,
)  # fmt: skip
from ehbench.control.nlc import linearising_current, signed_output
from ehbench.core.fields import check_bounds, fld
from ehbench.rig.signals import Y_DFD, Y_FD, Y_FL, Y_PB, Y_PT, Y_TS, Y_V

ACCELS = ("lvdt", "newton")
C_KL, C_VEPS, C_TAUF, C_G, C_NEWTON = range(N_MODEL, N_MODEL + 5)
# state: previous sign, started, previous velocity [m/s], acceleration estimate [m/s^2],
# filtered jerk [m/s^3]
S_SIGN, S_STARTED, S_VPREV, S_ACC, S_JERK = range(5)
N_STATE = 5


@dataclass(frozen=True)
class NLCLFParams:
    """Load-force NLC (Eq 25) with a load cell and smooth friction and inertia estimates."""

    k_l: float = fld(
        750.0,
        "1/s",
        "error dynamics gain of Eq (26)",
        lo=0.0,
        lo_open=True,
        plausible=(1.0, 5e4),
        shown="1/s",
    )
    v_eps: float = fld(5e-3, "m/s", "smoothing velocity of the friction estimate's tanh",
                       lo=0.0, lo_open=True, plausible=(1e-6, 0.1), shown="mm/s")  # fmt: skip
    accel: str = fld("lvdt", "", "acceleration estimate: 'lvdt' or 'newton'")
    tau_f: float = fld(2e-3, "s", "low-pass time constant of the acceleration and jerk "
                       "estimates", lo=0.0, plausible=(0.0, 0.1), shown="ms")  # fmt: skip
    g: float = fld(
        9.80665,
        "m/s^2",
        "gravity in the 'newton' acceleration estimate",
        lo=0.0,
        plausible=(0.0, 20.0),
        shown="m/s^2",
    )
    model: PlantModel = PlantModel()

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.accel not in ACCELS:
            raise ValueError(f"accel: {self.accel!r} is not one of {', '.join(ACCELS)}")


def pack(params: NLCLFParams, ctx: object = None) -> np.ndarray:
    """Packed vector: model head (m_p, c_v, F_c are read), then k_l, v_eps, tau_f, g and the
    estimate flag (1: newton)."""
    p = params
    tail = [p.k_l, p.v_eps, p.tau_f, p.g, float(p.accel == "newton")]
    return np.array([*pack_model(p.model), *tail], dtype=np.float64)


def initial_state(params: object = None, ctx: object = None) -> np.ndarray:
    """Previous sign +1, estimates zero, not yet started."""
    s = np.zeros(N_STATE)
    s[S_SIGN] = 1.0
    return s


@njit(cache=True)
def friction_estimate(cp: np.ndarray, v: float) -> tuple:
    """(F_f [N], dF_f/dv [N s/m]) of the smooth friction estimate."""
    th = math.tanh(v / cp[C_VEPS])
    return cp[M_CVISC] * v + cp[M_FC] * th, cp[M_CVISC] + cp[M_FC] / cp[C_VEPS] * (1.0 - th * th)


@njit(cache=True, inline="always")
def _lowpass(prev: float, u: float, tau: float, ts: float) -> float:
    """Backward-Euler first-order low-pass step."""
    return (tau * prev + ts * u) / (tau + ts)


@njit(cache=True)
def acceleration_estimate(cp: np.ndarray, cs: np.ndarray, y: np.ndarray, f_f: float) -> float:
    """a_hat [m/s^2]: 'newton' from the measured forces, or 'lvdt' (filtered difference of
    the measured velocity, 0 on the first sample)."""
    if cp[C_NEWTON] > 0.5:
        f_p = cp[M_AB] * y[Y_PB] - cp[M_AT] * y[Y_PT]
        return (f_p - y[Y_FL] - f_f) / cp[M_MP] - cp[C_G]
    if cs[S_STARTED] == 0.0:
        return 0.0
    ts = y[Y_TS]
    return _lowpass(cs[S_ACC], (y[Y_V] - cs[S_VPREV]) / ts, cp[C_TAUF], ts)


@njit(cache=True)
def inertia_friction_rate(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """dF_f/dt + m_p da_p/dt estimate [N/s]; advances the acceleration and jerk memory."""
    f_f, df_dv = friction_estimate(cp, y[Y_V])
    a_new = acceleration_estimate(cp, cs, y, f_f)
    if cs[S_STARTED] == 0.0:
        cs[S_STARTED] = 1.0
    else:
        ts = y[Y_TS]
        cs[S_JERK] = _lowpass(cs[S_JERK], (a_new - cs[S_ACC]) / ts, cp[C_TAUF], ts)
    cs[S_VPREV] = y[Y_V]
    cs[S_ACC] = a_new
    return df_dv * a_new + cp[M_MP] * cs[S_JERK]


@njit(cache=True)
def step(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """One sample of Eq (25) (signs as derived above): returns the commanded current [A]."""
    e = y[Y_FL] - y[Y_FD]
    v_cmd = y[Y_DFD] - cp[C_KL] * e + inertia_friction_rate(cp, cs, y)
    i_net = linearising_current(cp, y, v_cmd, cs[S_SIGN])
    return signed_output(cp, cs, i_net)
