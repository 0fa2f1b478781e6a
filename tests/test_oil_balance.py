"""The oil volume balance of each chamber from independently computed flows.

The flows are the valve's orifice equations (docs/model.md, Eqs 4-6 and 10-12 with the
per-port Cv_i, the laps u_i, the null offset and the regularised root), the internal leakage
C_L (p_t - p_b) and the external leakage C_Le p, evaluated in numpy on the *recorded* states
(x_v, p_b, p_t, p_Sv, p_Rv) and integrated in time; Eqs (1)-(2) say they equal
A dx_p + (1/beta_e) int V(x_p) dp, also taken from the recorded trace. Nothing is read from
the kernel's own flow variables, so an error in the rig's valve or leakage flows shows up as a
residual (unlike the identity checked in tests/test_physics.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from ehbench.sim.simulate import simulate

# Residual max |int q dt - (A dx + int V dp / beta)| / max |int q dt| observed 1.5e-6 (top
# 7.7e-7) at Ts = 0.1 ms (trapezoid rule on the samples); a margin of 13.
BALANCE_TOL = 2e-5
C_LE = 1e-13  # [m^3/(s Pa)], external leakage switched on (a fifth of C_L) so it is exercised


@pytest.fixture(scope="module")
def oil_case(nominal_case):
    """The nominal pulse's application (0.3 s) on the paper rig (spool lag, hoses), external
    leakage on, sampled at 0.1 ms with one RK4 step per sample."""
    rig = nominal_case.rig
    rig = dataclasses.replace(rig, actuator=dataclasses.replace(rig.actuator, C_Le=C_LE))
    sim = dataclasses.replace(nominal_case.sim, Ts=1e-4, substeps=1, duration=0.3)
    return dataclasses.replace(nominal_case, rig=rig, sim=sim)


@pytest.fixture(scope="module")
def oil_run(oil_case):
    traj = simulate(oil_case)
    assert traj.ok, traj.status
    return traj


def _root(dp: np.ndarray, dp_lam: float) -> np.ndarray:
    """s(dp) = dp / (dp^2 + dp_lam^2)^(1/4), the regularised sgn(dp) sqrt|dp| [Pa^0.5]."""
    return dp / (dp * dp + dp_lam * dp_lam) ** 0.25


def chamber_inflows(rig, traj, cv=None, leak_sign: float = 1.0, ext_sign: float = 1.0):
    """Net inflow (q_b + q_i - q_e,b, -q_t - q_i - q_e,t) [m^3/s] of each chamber per sample.

    ``cv`` replaces the four port coefficients and the signs flip the internal and external
    leakage terms: the negative controls.
    """
    a, v = rig.actuator, rig.valve
    cv1, cv2, cv3, cv4 = cv if cv is not None else (v.Cv1, v.Cv2, v.Cv3, v.Cv4)
    xo = traj["x_v"] - v.i_null
    pb, pt, ps, pr = traj["p_b"], traj["p_t"], traj["p_Sv"], traj["p_Rv"]
    q1 = cv1 * np.maximum(xo + v.u1, 0.0) * _root(ps - pb, v.dp_lam)
    q2 = cv2 * np.maximum(-xo + v.u2, 0.0) * _root(pb - pr, v.dp_lam)
    q3 = cv3 * np.maximum(xo + v.u3, 0.0) * _root(pt - pr, v.dp_lam)
    q4 = cv4 * np.maximum(-xo + v.u4, 0.0) * _root(ps - pt, v.dp_lam)
    qi = leak_sign * a.C_L * (pt - pb)
    return q1 - q2 + qi - ext_sign * a.C_Le * pb, -(q3 - q4) - qi - ext_sign * a.C_Le * pt


def balance_residuals(rig, traj, **flow_kw) -> tuple[float, float]:
    """Relative residual of each chamber's balance (bottom, top), as in the module docstring."""
    a, t, xp = rig.actuator, traj["t"], traj["x_p"]
    out = []
    for q, area, vol, p in zip(
        chamber_inflows(rig, traj, **flow_kw),
        (a.A_b, -a.A_t),
        (a.V_b + a.A_b * xp, a.V_t - a.A_t * xp),
        (traj["p_b"], traj["p_t"]),
        strict=True,
    ):
        inflow = cumulative_trapezoid(q, t, initial=0.0)
        stored = area * (xp - xp[0]) + cumulative_trapezoid(vol, p, initial=0.0) / a.beta_e
        out.append(float(np.max(np.abs(inflow - stored)) / np.max(np.abs(inflow))))
    return out[0], out[1]


def test_oil_balance_from_independent_flows(oil_case, oil_run):
    a = oil_case.rig.actuator
    assert np.ptp(oil_run["x_p"]) * a.A_b > 1.2e-7  # the run moved oil (0.29 mm of travel)
    bottom, top = balance_residuals(oil_case.rig, oil_run)
    assert bottom < BALANCE_TOL and top < BALANCE_TOL, (bottom, top)


def test_oil_balance_catches_a_one_percent_port_coefficient(oil_case, oil_run):
    """Port 1's Cv 1 % high (observed residual 3.5e-2 in the bottom chamber); port 3 (top to
    return, open with port 1 while the force rises) 1 % high shows in the top chamber."""
    v = oil_case.rig.valve
    bottom, _ = balance_residuals(oil_case.rig, oil_run, cv=(1.01 * v.Cv1, v.Cv2, v.Cv3, v.Cv4))
    assert bottom > BALANCE_TOL
    _, top = balance_residuals(oil_case.rig, oil_run, cv=(v.Cv1, v.Cv2, 1.01 * v.Cv3, v.Cv4))
    assert top > BALANCE_TOL


@pytest.mark.parametrize("which", ["leak_sign", "ext_sign"])
def test_oil_balance_catches_a_wrong_leakage_sign(oil_case, oil_run, which):
    """Internal leakage sign flipped: residual ~0.7 observed; external: a fifth of that."""
    bottom, top = balance_residuals(oil_case.rig, oil_run, **{which: -1.0})
    assert bottom > BALANCE_TOL and top > BALANCE_TOL, (bottom, top)
