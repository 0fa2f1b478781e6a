"""Near IO linearising controller in the load-pressure form, Eqs (27)-(35) of the paper.

For a symmetric actuator (A_b = A_t = A_p) with matched ports, the load pressure
p_L = p_b - p_t (27) replaces the two chamber pressures, which are taken as
p_b = (p_S + p_R + p_L)/2 and p_t = (p_S + p_R - p_L)/2 (Eqs 28-29). Then

    dF_p/dt = A_p dp_L/dt = f_F(x_p, v_p, p_L) + g_F(x_p, p_L, sgn i_v) i_v        (33)
    f_F = A_p f_pL                                                          (31), (34)
        = -A_p beta_e [v_p (A_p/V_b(x) + A_p/V_t(x)) + C_L p_L (1/V_b(x) + 1/V_t(x))]
    g_F = A_p g_pL                                                          (32), (35)
        = A_p beta_e C_v sqrt((p_S - p_R)/2) sqrt(1 - sgn(i_v) p_L/(p_S - p_R))
          (1/V_b(x) + 1/V_t(x))

and the control law is Eq (22) with these f_F and g_F:
``i_v = (dF_d/dt - k_o e_F - f_F)/g_F + i_v,off``, ``e_F = A_p p_L - F_d``.

Slips of the printed text used as corrected: Eq (33) writes A_r for A_t (the symmetric
actuator has A_b = A_t = A_p), and the sentence after Eq (35) says "Eqs (36) and (37)" where
it means (34) and (35). On states satisfying Eqs (28)-(29) this is algebraically the general
NLC (Eqs 16-17): p_S - p_b = p_t - p_R = (p_S - p_R - p_L)/2; elsewhere (chamber pressures
off the p_b + p_t = p_S + p_R line, unequal ports) the two differ, which is what the
load-pressure form neglects. The controller's model must have A_b = A_t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ehbench.control.model import M_AB, M_BETA, M_CL, M_CV, M_PR, M_PS, M_VB, M_VT, PlantModel
from ehbench.control.nlc import C_FF, C_KO, g_floor, signed_output
from ehbench.control.nlc import initial_state as initial_state  # the same state: sgn(i_v)
from ehbench.control.nlc import pack as pack  # the same vector (A_p is the model's A_b)
from ehbench.core.fields import check_bounds, fld
from ehbench.rig.signals import Y_DFD, Y_FD, Y_PB, Y_PT, Y_V, Y_X


@dataclass(frozen=True)
class NLCPLParams:
    """Load-pressure NLC (Eqs 30-35) for a symmetric actuator."""

    k_o: float = fld(
        750.0,
        "1/s",
        "error dynamics gain of Eq (21)",
        lo=0.0,
        lo_open=True,
        plausible=(1.0, 5e4),
        shown="1/s",
    )
    model: PlantModel = PlantModel()
    ff: float = fld(1.0, "-", "gain on the reference derivative dF_d/dt in v (1 in Eq 22)", lo=0.0)

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.model.A_t != self.model.A_b:
            raise ValueError(f"model.A_t: {self.model.A_t!r} != A_b = {self.model.A_b!r}; the "
                             "load-pressure form needs a symmetric actuator [m^2]")  # fmt: skip


@njit(cache=True)
def f_F_pl(cp: np.ndarray, x: float, v: float, p_l: float) -> float:
    """Eqs (31) and (34): A_p f_pL [N/s]."""
    ap, beta = cp[M_AB], cp[M_BETA]
    cb = 1.0 / (cp[M_VB] + ap * x)
    ct = 1.0 / (cp[M_VT] - ap * x)
    return ap * (-beta * v * (ap * cb + ap * ct) - beta * cp[M_CL] * p_l * (cb + ct))


@njit(cache=True)
def g_F_pl(cp: np.ndarray, x: float, p_l: float, sign: float) -> float:
    """Eqs (32) and (35): A_p g_pL [N/(s A)] for the sign of the net current."""
    ap, beta = cp[M_AB], cp[M_BETA]
    dp = cp[M_PS] - cp[M_PR]
    cb = 1.0 / (cp[M_VB] + ap * x)
    ct = 1.0 / (cp[M_VT] - ap * x)
    sgn = 1.0 if sign >= 0.0 else -1.0
    root = math.sqrt(max(1.0 - sgn * p_l / dp, 0.0))
    return ap * beta * cp[M_CV] * math.sqrt(0.5 * dp) * root * (cb + ct)


@njit(cache=True)
def step(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """One sample of Eq (22) with Eqs (34)-(35): returns the commanded current [A]."""
    p_l = y[Y_PB] - y[Y_PT]
    e = cp[M_AB] * p_l - y[Y_FD]
    g = g_F_pl(cp, y[Y_X], p_l, cs[0])
    g = max(g, g_floor(cp))  # the NLC's floor, so both forms agree at a rail as well
    i_net = (cp[C_FF] * y[Y_DFD] - cp[C_KO] * e - f_F_pl(cp, y[Y_X], y[Y_V], p_l)) / g
    return signed_output(cp, cs, i_net)
