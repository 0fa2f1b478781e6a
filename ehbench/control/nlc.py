"""Near input-output linearising force controller, Eqs (16), (17) and (22) of the paper.

    i_v = (ff dF_d/dt - k_o e_F - f_F) / g_F(sgn i_v) + i_v,off,     e_F = F_p - F_d

(ff = 1 in the paper; ff exists because beta_e x r in the model is exactly k_o / r with
ff = 1 / r: both f_F and g_F scale with beta_e.)

with the sign of i_v in g_F taken from the previous sample, as the paper does
(``sign_rule: previous``, the default). Since g_F > 0 on both branches, sgn(i_v) =
sgn(v - f_F) solves Eq (22) exactly; ``sign_rule: exact`` uses that sign instead
(docs/controllers.md). Every plant value comes from the controller's own
:class:`~ehbench.control.model.PlantModel`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ehbench.control.model import (
    M_AB,
    M_AT,
    M_BETA,
    M_CL,
    M_CV,
    M_IOFF,
    M_IRATED,
    M_PR,
    M_PS,
    M_VB,
    M_VT,
    N_MODEL,
    PlantModel,
    pack_model,
)  # fmt: skip
from ehbench.core.fields import check_bounds, fld
from ehbench.rig.signals import Y_DFD, Y_FD, Y_PB, Y_PT, Y_V, Y_X

C_KO = N_MODEL  # index of k_o in the packed vector
C_FF = N_MODEL + 1  # index of the feed-forward gain
C_SIGN = N_MODEL + 2  # index of the sign rule code (SIGN_RULES)
#: controller.sign_rule values and their codes in the packed vector
SIGN_RULES = {"previous": 0.0, "exact": 1.0}
N_STATE = 1  # previous sign of i_v


@dataclass(frozen=True)
class NLCParams:
    """Near IO linearising controller (Eq 22)."""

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
    sign_rule: str = fld(
        "previous",
        "",
        "sgn(i_v) in g_F: 'previous' sample's (the paper) or 'exact' = sgn(v - f_F)",
    )

    def __post_init__(self) -> None:
        if self.sign_rule not in SIGN_RULES:
            raise ValueError(f"sign_rule: {self.sign_rule!r} is not one of {tuple(SIGN_RULES)}")
        check_bounds(self)


def _rule(params: object) -> str:
    """The sign rule of params (the previous sign for the NLC variants that have none)."""
    return getattr(params, "sign_rule", "previous")


def pack(params: NLCParams, ctx: object = None) -> np.ndarray:
    """Packed parameter vector: the model values, k_o, the feed-forward gain, the sign rule."""
    return np.array(
        [*pack_model(params.model), params.k_o, params.ff, SIGN_RULES[_rule(params)]],
        dtype=np.float64,
    )


def initial_state(params: object = None, ctx: object = None) -> np.ndarray:
    return np.ones(N_STATE)


@njit(cache=True, inline="always")
def ssqrt(dp: float) -> float:
    """sgn(dp) sqrt|dp|."""
    return math.copysign(math.sqrt(abs(dp)), dp)


@njit(cache=True)
def f_F(cp: np.ndarray, x: float, v: float, pb: float, pt: float) -> float:
    """Eq (16) [N/s]."""
    beta, ab, at = cp[M_BETA], cp[M_AB], cp[M_AT]
    vb = cp[M_VB] + ab * x
    vt = cp[M_VT] - at * x
    return -v * beta * (ab * ab / vb + at * at / vt) + beta * cp[M_CL] * (pt - pb) * (
        ab / vb + at / vt
    )


@njit(cache=True)
def g_F(cp: np.ndarray, x: float, pb: float, pt: float, sign: float) -> float:
    """Eq (17) [N/(s A)] for the sign of the net current."""
    beta, ab, at, cv = cp[M_BETA], cp[M_AB], cp[M_AT], cp[M_CV]
    ps, pr = cp[M_PS], cp[M_PR]
    vb = cp[M_VB] + ab * x
    vt = cp[M_VT] - at * x
    if sign >= 0.0:
        return beta * cv * (ab / vb * ssqrt(ps - pb) + at / vt * ssqrt(pt - pr))
    return beta * cv * (ab / vb * ssqrt(pb - pr) + at / vt * ssqrt(ps - pt))


@njit(cache=True)
def g_floor(cp: np.ndarray) -> float:
    """The floor that keeps g_F away from zero (pressure at a rail) [N/(s A)]."""
    return 1e-3 * cp[M_BETA] * cp[M_CV] * cp[M_AB] / cp[M_VB] * math.sqrt(cp[M_PS] - cp[M_PR])


@njit(cache=True)
def linearising_current(cp: np.ndarray, y: np.ndarray, v_cmd: float, sign: float) -> float:
    """Net current (v_cmd - f_F)/g_F, with g_F kept away from zero (pressure at a rail)."""
    g = g_F(cp, y[Y_X], y[Y_PB], y[Y_PT], sign)
    g = max(g, g_floor(cp))
    return (v_cmd - f_F(cp, y[Y_X], y[Y_V], y[Y_PB], y[Y_PT])) / g


@njit(cache=True)
def signed_output(cp: np.ndarray, cs: np.ndarray, i_net: float) -> float:
    """The commanded current [A] of a linearising controller: the net current limited to
    the rated current, its sign kept in cs[0] for the next sample's g_F, plus the offset."""
    lim = cp[M_IRATED]
    i_net = min(max(i_net, -lim), lim)
    cs[0] = 1.0 if i_net >= 0.0 else -1.0
    return i_net + cp[M_IOFF]


@njit(cache=True)
def step(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """One sample of Eq (22): returns the commanded current [A]; cs[0] holds sgn(i_v) of the
    previous sample (used by the 'previous' rule; the 'exact' rule takes sgn(v - f_F))."""
    e = cp[M_AB] * y[Y_PB] - cp[M_AT] * y[Y_PT] - y[Y_FD]
    v_cmd = cp[C_FF] * y[Y_DFD] - cp[C_KO] * e
    sign = cs[0]
    if cp[C_SIGN] > 0.5:
        sign = 1.0 if v_cmd - f_F(cp, y[Y_X], y[Y_V], y[Y_PB], y[Y_PT]) >= 0.0 else -1.0
    i_net = linearising_current(cp, y, v_cmd, sign)
    return signed_output(cp, cs, i_net)
