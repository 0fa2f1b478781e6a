"""The plant equations, compiled: Eqs (1)-(9) of the paper plus what the controller neglects.

The parameters are packed into one float64 vector (:func:`pack_rig`, indices ``P_*``) and the
state into another (indices ``X_*``); :func:`rhs` is the single definition of the model's
derivative, used by the RK4 kernel and by the scipy reference integrator alike.

State vector (SI):
    x_p [m], v_p [m/s], p_b [Pa], p_t [Pa], x_v [A, current-equivalent], dx_v/dt [A/s],
    p_Sv [Pa] (supply at the valve), q_S [m^3/s] (supply hose flow), p_Rv [Pa], q_R [m^3/s],
    z [-] (Dahl hysteresis state), Q_b [m^3], Q_t [m^3] (accumulated net flow into each
    chamber, for the volume balance), z_f [m] (LuGre bristle deflection of the seal friction).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ehbench.rig.params import FRICTION_MODELS, RigParams

# --- state indices -------------------------------------------------------------------------
X_XP, X_VP, X_PB, X_PT, X_XV, X_DXV, X_PSV, X_QS, X_PRV, X_QR, X_Z, X_QB, X_QT, X_ZF = range(14)
N_STATE = 14
STATE_NAMES = (
    "x_p", "v_p", "p_b", "p_t", "x_v", "dx_v", "p_Sv", "q_S", "p_Rv", "q_R", "z", "Q_b", "Q_t",
    "z_f",
)  # fmt: skip

# --- parameter indices (the order of PARAM_FIELDS) -----------------------------------------
PARAM_FIELDS = (
    "actuator.A_b", "actuator.A_t", "actuator.V_b", "actuator.V_t", "actuator.stroke",
    "actuator.m_p", "actuator.beta_e", "actuator.C_L", "actuator.C_Le", "actuator.g",
    "valve.Cv1", "valve.Cv2", "valve.Cv3", "valve.Cv4", "valve.u1", "valve.u2", "valve.u3",
    "valve.u4", "valve.i_rated", "valve.i_null", "valve.dp_lam", "valve.spool_dynamics",
    "valve.f_n", "valve.zeta",
    "specimen.K_s", "specimen.c_s", "specimen.x_s0", "specimen.F_hyst", "specimen.x_hyst",
    "friction.F_c", "friction.F_s", "friction.v_s", "friction.v_eps", "friction.c_v",
    "supply.p_S", "supply.p_R", "supply.lines", "supply.L_hose", "supply.R_hose",
    "supply.C_hose", "friction.model", "friction.sigma0", "friction.sigma1",
)  # fmt: skip
(
    P_AB, P_AT, P_VB, P_VT, P_STROKE, P_M, P_BETA, P_CL, P_CLE, P_G,
    P_CV1, P_CV2, P_CV3, P_CV4, P_U1, P_U2, P_U3, P_U4, P_IRATED, P_INULL, P_DPLAM, P_SPOOL,
    P_FN, P_ZETA,
    P_KS, P_CS, P_XS0, P_FH, P_XH,
    P_FC, P_FS, P_VS, P_VEPS, P_CVISC,
    P_PS, P_PR, P_LINES, P_LH, P_RH, P_CH, P_FMODEL, P_SIG0, P_SIG1,
) = range(len(PARAM_FIELDS))  # fmt: skip
N_PARAM = len(PARAM_FIELDS)


def _get(obj: object, dotted: str) -> float:
    if dotted == "specimen.F_hyst":  # the force its loss factor eta implies, if eta is given
        return float(obj.specimen.F_hyst_eff)  # type: ignore[attr-defined]
    for part in dotted.split("."):
        obj = getattr(obj, part)
    if dotted == "friction.model":
        return FRICTION_MODELS[obj]  # type: ignore[index]
    return float(obj)  # type: ignore[arg-type]


def pack_rig(rig: RigParams) -> np.ndarray:
    """Flatten the rig parameters into the kernel's parameter vector (SI)."""
    return np.array([_get(rig, name) for name in PARAM_FIELDS], dtype=np.float64)


@njit(cache=True, inline="always")
def sg(x: float) -> float:
    """Eq (6): x for x >= 0, else 0."""
    return x if x > 0.0 else 0.0


@njit(cache=True, inline="always")
def orifice(dp: float, dp_lam: float) -> float:
    """sgn(dp) sqrt|dp|, regularised to a laminar (linear) law for |dp| << dp_lam.

    ``dp / (dp^2 + dp_lam^2)^(1/4)``: the relative error against sqrt is below
    (dp_lam/dp)^2 / 4 for |dp| > dp_lam, and the slope at zero is 1/sqrt(dp_lam).
    """
    return dp / math.sqrt(math.sqrt(dp * dp + dp_lam * dp_lam))


@njit(cache=True)
def valve_flows(xv: float, pb: float, pt: float, ps: float, pr: float, p: np.ndarray):
    """Port flows (q1, q2, q3, q4) [m^3/s] of Eqs (4)-(5) in current-equivalent units.

    q_b = q1 - q2 flows to the bottom chamber, q_t = q3 - q4 from the top chamber.
    """
    xo = xv - p[P_INULL]  # Eq (10): net spool position x_v - x_v,off
    dl = p[P_DPLAM]
    q1 = p[P_CV1] * sg(xo + p[P_U1]) * orifice(ps - pb, dl)
    q2 = p[P_CV2] * sg(-xo + p[P_U2]) * orifice(pb - pr, dl)
    q3 = p[P_CV3] * sg(xo + p[P_U3]) * orifice(pt - pr, dl)
    q4 = p[P_CV4] * sg(-xo + p[P_U4]) * orifice(ps - pt, dl)
    return q1, q2, q3, q4


@njit(cache=True, inline="always")
def stribeck_level(v: float, p: np.ndarray) -> float:
    """g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2) [N], the sliding friction level."""
    fc, fs = p[P_FC], p[P_FS]
    return fc if fs == fc else fc + (fs - fc) * math.exp(-((v / p[P_VS]) ** 2))


@njit(cache=True, inline="always")
def lugre_rate(v: float, zf: float, p: np.ndarray) -> float:
    """LuGre bristle rate dz_f/dt = v - sigma0 |v| z_f / g(v) [m/s] (0 without friction)."""
    g = stribeck_level(v, p)
    return v - p[P_SIG0] * abs(v) * zf / g if g > 0.0 else 0.0


@njit(cache=True, inline="always")
def friction_and_rate(v: float, zf: float, p: np.ndarray) -> tuple[float, float]:
    """(seal friction [N], bristle rate dz_f/dt [m/s]) at velocity v [m/s] and deflection
    z_f [m]: the bristle rate is computed once for both (it is 0 for the tanh model)."""
    if p[P_FMODEL] > 0.5:
        rate = lugre_rate(v, zf, p)
        return p[P_SIG0] * zf + p[P_SIG1] * rate + p[P_CVISC] * v, rate
    return p[P_CVISC] * v + stribeck_level(v, p) * math.tanh(v / p[P_VEPS]), 0.0


@njit(cache=True, inline="always")
def friction_force(v: float, zf: float, p: np.ndarray) -> float:
    """Seal friction [N] opposing the velocity v [m/s]. LuGre (P_FMODEL = 1):
    sigma0 z_f + sigma1 dz_f/dt + sigma2 v with sigma2 = c_v; tanh (0): viscous + smoothed
    Coulomb/Stribeck level, c_v v + g(v) tanh(v / v_eps)."""
    return friction_and_rate(v, zf, p)[0]


@njit(cache=True, inline="always")
def specimen_force(xp: float, vp: float, z: float, p: np.ndarray) -> float:
    """Specimen reaction F_L [N] (compression positive against the piston)."""
    return p[P_KS] * (xp - p[P_XS0]) + p[P_CS] * vp + p[P_FH] * z


@njit(cache=True, inline="always")
def dahl_rate(v: float, z: float, p: np.ndarray) -> float:
    """Dahl hysteresis of the specimen: dz/dt = (v - |v| z) / x_hyst, i.e. dz/dx =
    (1 - z sgn v) / x_hyst (rate independent); 0 when the element is off."""
    return (v - abs(v) * z) / p[P_XH] if p[P_FH] > 0.0 else 0.0


@njit(cache=True, inline="always")
def saturate(u: float, lim: float) -> float:
    return min(max(u, -lim), lim)


@njit(cache=True, inline="always")
def _cavitation_floor(pressure: float, rate: float) -> float:
    """dp/dt of a hose-end node, held at zero once the pressure reaches 0 and still falls."""
    return 0.0 if pressure <= 0.0 and rate < 0.0 else rate


@njit(cache=True)
def rhs(x: np.ndarray, i_in: float, p: np.ndarray, dx: np.ndarray) -> None:
    """The model's time derivative dx/dt for the applied current ``i_in`` [A] (written in dx)."""
    xp, vp, pb, pt = x[X_XP], x[X_VP], x[X_PB], x[X_PT]
    i_sat = saturate(i_in, p[P_IRATED])
    if p[P_SPOOL] > 0.5:
        wn = 2.0 * math.pi * p[P_FN]
        xv = x[X_XV]
        dx[X_XV] = x[X_DXV]
        dx[X_DXV] = wn * wn * (i_sat - xv) - 2.0 * p[P_ZETA] * wn * x[X_DXV]
    else:
        xv = i_sat
        dx[X_XV] = 0.0
        dx[X_DXV] = 0.0
    lines = p[P_LINES] > 0.5
    ps = x[X_PSV] if lines else p[P_PS]
    pr = x[X_PRV] if lines else p[P_PR]
    q1, q2, q3, q4 = valve_flows(xv, pb, pt, ps, pr, p)
    qi = p[P_CL] * (pt - pb)  # Eq (3)
    qnb = q1 - q2 + qi - p[P_CLE] * pb  # net inflow to the bottom chamber, Eq (1)
    qnt = -(q3 - q4) - qi - p[P_CLE] * pt  # net inflow to the top chamber, Eq (2)
    vb = p[P_VB] + p[P_AB] * xp
    vt = p[P_VT] - p[P_AT] * xp
    beta = p[P_BETA]
    dx[X_PB] = beta / vb * (qnb - p[P_AB] * vp)
    dx[X_PT] = beta / vt * (qnt + p[P_AT] * vp)
    dx[X_QB] = qnb
    dx[X_QT] = qnt
    z = x[X_Z]
    zf = x[X_ZF]
    f_fr, zf_rate = friction_and_rate(vp, zf, p)
    f_net = p[P_AB] * pb - p[P_AT] * pt - specimen_force(xp, vp, z, p) - f_fr
    dx[X_XP] = vp  # Eq (8)
    dx[X_VP] = f_net / p[P_M] - p[P_G]  # Eq (9)
    # Dahl: dz/dx = (1 - z sgn v)/x_hyst; the exact |v| keeps |z| <= 1 (a tanh(v/v_eps)
    # sign would let z settle at 1/tanh(v/v_eps) > 1 in slow motion)
    dx[X_Z] = dahl_rate(vp, z, p)
    dx[X_ZF] = zf_rate
    if lines:
        # the hose-end volume cannot be pulled below zero pressure: the oil cavitates there
        # (vapour pressure ~0) instead of going into tension
        dx[X_PSV] = _cavitation_floor(ps, (x[X_QS] - (q1 + q4)) / p[P_CH])
        dx[X_QS] = (p[P_PS] - ps - p[P_RH] * x[X_QS]) / p[P_LH]
        dx[X_PRV] = _cavitation_floor(pr, ((q2 + q3) - x[X_QR]) / p[P_CH])
        dx[X_QR] = (pr - p[P_PR] - p[P_RH] * x[X_QR]) / p[P_LH]
    else:
        dx[X_PSV] = 0.0
        dx[X_QS] = 0.0
        dx[X_PRV] = 0.0
        dx[X_QR] = 0.0


#: largest h * sigma0 |v| / g(v) of one RK4 step on the LuGre bristle (the real-axis
#: stability bound of RK4 is 2.79); a substep above it is split (see rk4_interval)
BRISTLE_STEP_LIMIT = 1.0


@njit(cache=True, inline="always")
def bristle_rate_bound(x: np.ndarray, p: np.ndarray) -> float:
    """The LuGre bristle eigenvalue sigma0 |v| / g(v) [1/s] at the state x (0 when off)."""
    if p[P_FMODEL] < 0.5:
        return 0.0
    g = stribeck_level(x[X_VP], p)
    return p[P_SIG0] * abs(x[X_VP]) / g if g > 0.0 else 0.0


@njit(cache=True, inline="always")
def bristle_safe_speed(p: np.ndarray, h: float) -> float:
    """A speed [m/s] at or below which no substep of length h is split: half of
    min(F_c, F_s) / (h sigma0). g(v) >= min(F_c, F_s) in floating point too, so
    h sigma0 |v| / g(v) <= 1/2 (to rounding) < BRISTLE_STEP_LIMIT there. -1 (the exact
    check at every substep) when the bound is off, F_c or F_s is not > 0, or sigma0 is not."""
    gmin = min(p[P_FC], p[P_FS])
    if p[P_FMODEL] < 0.5 or not gmin > 0.0 or not p[P_SIG0] > 0.0:
        return -1.0
    return 0.5 * BRISTLE_STEP_LIMIT * gmin / (h * p[P_SIG0])


@njit(cache=True)
def rk4_interval(
    x: np.ndarray, i_in: float, p: np.ndarray, dt: float, n: int, work: np.ndarray
) -> None:
    """Advance x in place over dt with n fixed RK4 steps, the current held (ZOH).

    The LuGre bristle is stiff in fast sliding (eigenvalue sigma0 |v| / g(v)): a step whose
    h times that bound exceeds BRISTLE_STEP_LIMIT is split into equal RK4 steps below it,
    so the explicit scheme stays stable and accurate; below the limit (every step of the
    nominal runs) the n steps are plain RK4. The bound is evaluated only above
    :func:`bristle_safe_speed` (below it no step can split) and never for the tanh model.
    ``work`` is caller-owned scratch of shape (5, len(x)), so the hot loop allocates
    nothing; its rows are taken once per interval (a view per substep cost 25 % of the
    kernel).
    """
    h = dt / n
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    m = x.shape[0]
    lugre = p[P_FMODEL] > 0.5
    v_safe = bristle_safe_speed(p, h)
    for _ in range(n):
        hs, steps = h, 1
        if lugre and not abs(x[X_VP]) <= v_safe:
            split = int(math.ceil(h * bristle_rate_bound(x, p) / BRISTLE_STEP_LIMIT))
            if split > 1:
                hs, steps = h / split, split
        for _ in range(steps):  # RK4 written out: an inline helper taking the five rows as
            rhs(x, i_in, p, k1)  # arguments measured 3.68 against 2.90 ms per simulated s
            for j in range(m):
                xt[j] = x[j] + 0.5 * hs * k1[j]
            rhs(xt, i_in, p, k2)
            for j in range(m):
                xt[j] = x[j] + 0.5 * hs * k2[j]
            rhs(xt, i_in, p, k3)
            for j in range(m):
                xt[j] = x[j] + hs * k3[j]
            rhs(xt, i_in, p, k4)
            for j in range(m):
                x[j] += hs / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


def equilibrium_state(rig: RigParams, F0: float) -> np.ndarray:
    """A static state with pressure force F0 [N]: spool centred, Eqs (28)-(29) pressures,
    piston where specimen and gravity balance F0 (friction zero at rest: bristles relaxed)."""
    a, s = rig.actuator, rig.supply
    x = np.zeros(N_STATE)
    spring_k = rig.specimen.K_s
    f_spec = F0 - a.m_p * a.g
    x[X_XP] = rig.specimen.x_s0 + (f_spec / spring_k if spring_k > 0 else 0.0)
    # F0 = A_b p_b - A_t p_t with p_b + p_t = p_S + p_R
    x[X_PB] = (F0 + a.A_t * (s.p_S + s.p_R)) / (a.A_b + a.A_t)
    x[X_PT] = s.p_S + s.p_R - x[X_PB]
    x[X_PSV] = s.p_S
    x[X_PRV] = s.p_R
    return x
