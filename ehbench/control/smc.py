"""Sliding-mode force controller with a boundary layer, Eqs (36)-(38) of the paper.

    i_v = (dF_d/dt - K sat(S / Phi) - f_F) / g_F(sgn i_v) + i_v,off,    S = F_m - F_d

with f_F, g_F the controller model's Eqs (16)-(17) (the NLC's, same previous-sample sign
rule, same current limit). Inside the layer (|S| <= Phi), K sat(S/Phi) = (K/Phi) S, so the
law *is* the NLC of Eq (22) with k_o = K/Phi; the kernel computes it through the NLC's own
functions with k_o = K/Phi, so the two give the same current for the same inputs.

The gain K [N/s] is either given (``gain = "given"``) or computed at every sample from the
bounds of Eq (38) (``gain = "bounds"``):

    K = delta_g (eta + delta_f) + |1 - delta_g| |dF_d/dt - f_F|

where the true and model input gains satisfy 1/delta_g <= g_F/g_F_hat <= delta_g, the drift
error |f_F - f_F_hat| <= delta_f [N/s], and eta [N/s] is the reaching rate: outside the
layer S dS/dt <= -eta |S|, so S reaches the layer within |S(0)|/eta (Slotine & Li, 1991,
Sec 7.1; Eq (38) is their K >= beta (F + eta) + (beta - 1)|u_hat|).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ehbench.control.model import M_AB, M_AT, N_MODEL, PlantModel, pack_model
from ehbench.control.nlc import f_F, linearising_current, signed_output
from ehbench.core.fields import check_bounds, fld
from ehbench.rig.signals import Y_DFD, Y_FD, Y_PB, Y_PT, Y_V, Y_X

GAINS = ("given", "bounds")
C_PHI, C_K, C_BOUNDS, C_DG, C_DF, C_ETA = range(N_MODEL, N_MODEL + 6)
N_STATE = 1  # previous sign of i_v


@dataclass(frozen=True)
class SMCParams:
    """Sliding-mode controller of Eq (36) with boundary layer Phi."""

    Phi: float = fld(
        200.0,
        "N",
        "boundary layer thickness",
        lo=0.0,
        lo_open=True,
        plausible=(1.0, 1e4),
        shown="N",
    )
    gain: str = fld("given", "", "'given' (use K) or 'bounds' (K from Eq (38) each sample)")
    K: float = fld(1.5e5, "N/s", "switching gain (given); K/Phi = 750 1/s is the nominal "
                   "NLC inside the layer", lo=0.0, plausible=(0.0, 1e8), shown="kN/s")  # fmt: skip
    delta_g: float = fld(1.3, "", "input gain ratio bound of Eq (38), >= 1", lo=1.0)
    delta_f: float = fld(
        2.0e4,
        "N/s",
        "bound on |f_F - f_F_hat| of Eq (38)",
        lo=0.0,
        plausible=(0.0, 1e8),
        shown="kN/s",
    )
    eta: float = fld(
        1.0e4,
        "N/s",
        "reaching rate of Eq (38)",
        lo=0.0,
        lo_open=True,
        plausible=(1.0, 1e8),
        shown="kN/s",
    )
    model: PlantModel = PlantModel()

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.gain not in GAINS:
            raise ValueError(f"gain: {self.gain!r} is not one of {', '.join(GAINS)}")


def pack(params: SMCParams, ctx: object = None) -> np.ndarray:
    """Packed vector: model head, then Phi, K, bounds flag, delta_g, delta_f, eta."""
    p = params
    tail = [p.Phi, p.K, float(p.gain == "bounds"), p.delta_g, p.delta_f, p.eta]
    return np.array([*pack_model(p.model), *tail], dtype=np.float64)


def initial_state(params: object = None, ctx: object = None) -> np.ndarray:
    return np.ones(N_STATE)


def bound_gain(delta_g: float, delta_f: float, eta: float, dfd_minus_f: float) -> float:
    """Eq (38) with equality [N/s]: the smallest K that guarantees the reaching rate eta."""
    return delta_g * (eta + delta_f) + abs(1.0 - delta_g) * abs(dfd_minus_f)


@njit(cache=True)
def gain(cp: np.ndarray, y: np.ndarray) -> float:
    """K [N/s] of this sample: given, or Eq (38) at the measured state."""
    if cp[C_BOUNDS] < 0.5:
        return cp[C_K]
    f_hat = f_F(cp, y[Y_X], y[Y_V], y[Y_PB], y[Y_PT])
    return cp[C_DG] * (cp[C_ETA] + cp[C_DF]) + abs(1.0 - cp[C_DG]) * abs(y[Y_DFD] - f_hat)


@njit(cache=True)
def step(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """One sample of Eq (36): returns the commanded current [A]; cs[0] holds sgn(i_v) of the
    previous sample."""
    s = cp[M_AB] * y[Y_PB] - cp[M_AT] * y[Y_PT] - y[Y_FD]
    k = gain(cp, y)
    phi = cp[C_PHI]
    if abs(s) <= phi:
        k_o = k / phi  # the NLC with k_o = K/Phi, computed as the NLC does
        v_cmd = y[Y_DFD] - k_o * s
    else:
        v_cmd = y[Y_DFD] - k * math.copysign(1.0, s)
    i_net = linearising_current(cp, y, v_cmd, cs[0])
    return signed_output(cp, cs, i_net)
