"""The servovalve and chamber equations against an independent numpy implementation of the
paper's Eqs (1)-(6) and (11)-(12), the laminar regularisation's stated bounds, and the spool's
second-order step response against its analytic solution."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ehbench.rig import model as m
from ehbench.rig.params import Actuator, RigParams, Valve
from ehbench.rig.presets import paper

MPA = 1e6
# Port coefficients of Table A.1 [m^3/(s A Pa^0.5)], laps of either sign and a null offset [A]
VALVE = Valve(u1=2e-4, u2=-1e-4, u3=-2e-4, u4=1e-4, i_null=3e-4)
RIG = dataclasses.replace(
    paper(), valve=VALVE, actuator=Actuator(C_Le=2e-14)
)  # external leakage on too, so every term of Eqs (1)-(2) is exercised
PS, PR = RIG.supply.p_S, RIG.supply.p_R


def _ssqrt(dp):
    return np.sign(dp) * np.sqrt(np.abs(dp))


def _sg(x):
    """Eq (6)."""
    return np.maximum(x, 0.0)


def paper_ports(xv, pb, pt, v: Valve = VALVE, ps=PS, pr=PR):
    """Port flows of Eqs (4)-(5) with Eq (10)'s net spool position x_v - x_v,off
    (current-equivalent, so the coefficients are the Cv_i of Eqs (11)-(13)):
    (q_b = p1 - p2 into the bottom, q_t = p3 - p4 out of the top)."""
    x = xv - v.i_null
    return (
        v.Cv1 * _sg(x + v.u1) * _ssqrt(ps - pb),
        v.Cv2 * _sg(-x + v.u2) * _ssqrt(pb - pr),
        v.Cv3 * _sg(x + v.u3) * _ssqrt(pt - pr),
        v.Cv4 * _sg(-x + v.u4) * _ssqrt(ps - pt),
    )


def paper_flows(xv, pb, pt):
    """(q_b, q_t) of Eqs (11)-(12) and the sums (|p1| + |p2|, |p3| + |p4|) their errors scale
    with."""
    p1, p2, p3, p4 = paper_ports(xv, pb, pt)
    return p1 - p2, p3 - p4, abs(p1) + abs(p2), abs(p3) + abs(p4)


def kernel_flows(xv, pb, pt, rig: RigParams = RIG, ps=PS, pr=PR):
    q1, q2, q3, q4 = m.valve_flows(xv, pb, pt, ps, pr, m.pack_rig(rig))
    return q1 - q2, q3 - q4


def _bound(dp: float, dp_lam: float) -> float:
    """Relative error bound of the regularised orifice law for |dp| > dp_lam: (dp_lam/dp)^2/4."""
    return 0.25 * (dp_lam / dp) ** 2


# spool positions across null, the laps and the offset [A]; pressures with every drop at least
# 1 MPa (50 dp_lam), including reversed drops (p_b above p_S, p_t below... p_R is not crossed)
XV = (-8e-3, -2e-4, 0.0, 1e-4, 3e-4, 4e-4, 5e-3)
PRESSURES = ((5 * MPA, 15 * MPA), (10.5 * MPA, 10.5 * MPA), (15 * MPA, 3 * MPA),
             (24 * MPA, 8 * MPA), (2 * MPA, 25 * MPA))  # fmt: skip


@pytest.mark.parametrize(("pb", "pt"), PRESSURES)
def test_static_valve_flow_equals_eqs_11_12(pb, pt):
    dl = VALVE.dp_lam
    drops = [abs(d) for d in (PS - pb, pb - PR, pt - PR, PS - pt)]
    assert min(drops) >= 50 * dl
    rel = _bound(min(drops), dl) + 1e-12  # the stated bound at the smallest drop
    for xv in XV:
        qb, qt = kernel_flows(xv, pb, pt)
        eb, et, scale_b, scale_t = paper_flows(xv, pb, pt)
        assert abs(qb - eb) <= rel * scale_b, (xv, pb, pt)
        assert abs(qt - et) <= rel * scale_t, (xv, pb, pt)
    assert any(kernel_flows(xv, pb, pt)[0] != 0.0 for xv in XV)


def test_flow_is_zero_between_the_lands_at_the_null_offset():
    """Critically centred ports (no lap): every port is shut at x_v = x_v,off."""
    rig = dataclasses.replace(RIG, valve=Valve(i_null=3e-4))
    q = m.valve_flows(3e-4, 8 * MPA, 12 * MPA, PS, PR, m.pack_rig(rig))
    assert q == (0.0, 0.0, 0.0, 0.0)
    q = m.valve_flows(3e-4 + 1e-5, 8 * MPA, 12 * MPA, PS, PR, m.pack_rig(rig))
    assert q[0] > 0 and q[2] > 0 and q[1] == 0 and q[3] == 0


def test_regularisation_error_follows_its_bound():
    """dp / (dp^2 + dp_lam^2)^(1/4) falls short of sqrt(dp) by 1 - (1 + r^2)^(-1/4), r =
    dp_lam/dp: below r^2/4 and above r^2/4 - 5 r^4/32 (alternating series)."""
    dl = 2e4
    for dp in np.geomspace(dl, 1e3 * dl, 25):
        r = dl / dp
        rel = 1.0 - m.orifice(dp, dl) / math.sqrt(dp)
        assert 0.25 * r * r - 5 / 32 * r**4 - 1e-15 <= rel <= 0.25 * r * r + 1e-15
        assert m.orifice(-dp, dl) == -m.orifice(dp, dl)


def test_laminar_region_slope():
    """Near zero drop the law is laminar: q = Cv x dp / sqrt(dp_lam) (1 - (dp/dp_lam)^2/4 +
    ...); the port conductance at dp = 0 is Cv x / sqrt(dp_lam)."""
    dl, xv = VALVE.dp_lam, 2e-3
    rig = dataclasses.replace(RIG, valve=dataclasses.replace(VALVE, u1=0.0, i_null=0.0))
    p = m.pack_rig(rig)
    slope = VALVE.Cv1 * xv / math.sqrt(dl)
    for dp in (-1e-2 * dl, -1e-3 * dl, 1e-3 * dl, 1e-2 * dl):
        q1 = m.valve_flows(xv, PS - dp, 10 * MPA, PS, PR, p)[0]
        assert q1 / dp == pytest.approx(slope, rel=0.25 * (dp / dl) ** 2 + 1e-12)
    assert m.valve_flows(xv, PS, 10 * MPA, PS, PR, p)[0] == 0.0


# --- the chamber and piston equations at given states -------------------------------------


def _state(xp, vp, pb, pt, xv=0.0, z=0.0):
    x = np.zeros(m.N_STATE)
    x[m.X_XP], x[m.X_VP], x[m.X_PB], x[m.X_PT] = xp, vp, pb, pt
    x[m.X_XV], x[m.X_Z] = xv, z
    x[m.X_PSV], x[m.X_PRV] = RIG.supply.p_S, RIG.supply.p_R  # valve-port pressures (hose model)
    return x


@pytest.mark.parametrize(
    ("xp", "vp", "pb", "pt", "i"),
    [(0.0, 0.0, 10 * MPA, 10 * MPA, 0.0), (0.02, 0.05, 14 * MPA, 6 * MPA, 4e-3),
     (-0.03, -0.1, 4 * MPA, 17 * MPA, -6e-3), (0.01, 0.0, 24 * MPA, 2 * MPA, 2e-4)],
)  # fmt: skip
def test_chamber_pressure_derivatives_equal_eqs_1_to_3(xp, vp, pb, pt, i):
    """Eqs (1)-(3): dp_b/dt = beta/(V_b + A_b x_p)(q_b - A_b v_p + q_i - q_eb) and
    dp_t/dt = beta/(V_t - A_t x_p)(-q_t + A_t v_p - q_i - q_et), q_i = C_L (p_t - p_b),
    q_e = C_Le p; without spool lag x_v = i."""
    rig = dataclasses.replace(RIG, valve=dataclasses.replace(VALVE, spool_dynamics=False))
    a = rig.actuator
    dx = np.empty(m.N_STATE)
    m.rhs(_state(xp, vp, pb, pt), i, m.pack_rig(rig), dx)
    qb, qt, scale_b, scale_t = paper_flows(i, pb, pt)
    qi = a.C_L * (pt - pb)
    vb, vt = a.V_b + a.A_b * xp, a.V_t - a.A_t * xp
    dpb = a.beta_e / vb * (qb - a.A_b * vp + qi - a.C_Le * pb)
    dpt = a.beta_e / vt * (-qt + a.A_t * vp - qi - a.C_Le * pt)
    # the kernel's flows are within the regularisation bound of Eqs (11)-(12); drops >= 2 MPa
    rel = _bound(2 * MPA, VALVE.dp_lam)
    assert abs(dx[m.X_PB] - dpb) <= a.beta_e / vb * rel * scale_b + 1e-12 * abs(dpb)
    assert abs(dx[m.X_PT] - dpt) <= a.beta_e / vt * rel * scale_t + 1e-12 * abs(dpt)
    # the carried net inflows are the bracket of Eqs (1)-(2)
    assert dx[m.X_QB] == pytest.approx(dx[m.X_PB] * vb / a.beta_e + a.A_b * vp, rel=1e-12)
    assert dx[m.X_QT] == pytest.approx(dx[m.X_PT] * vt / a.beta_e - a.A_t * vp, rel=1e-12)
    assert dx[m.X_XP] == vp  # Eq (8)


def test_piston_acceleration_at_rest_equals_eq_9():
    """Eq (9) at v_p = 0 (friction zero): (A_b p_b - A_t p_t - F_L)/m_p - g, with the specimen
    F_L = K_s (x_p - x_s0) + F_hyst z."""
    rig = dataclasses.replace(
        paper(), specimen=dataclasses.replace(paper().specimen, F_hyst=50.0, eta=0.0)
    )
    a, s = rig.actuator, rig.specimen
    xp, pb, pt, z = 1.5e-3, 13 * MPA, 9 * MPA, 0.4
    dx = np.empty(m.N_STATE)
    m.rhs(_state(xp, 0.0, pb, pt, z=z), 0.0, m.pack_rig(rig), dx)
    f_l = s.K_s * (xp - s.x_s0) + s.F_hyst * z
    assert dx[m.X_VP] == pytest.approx((a.A_b * pb - a.A_t * pt - f_l) / a.m_p - a.g, rel=1e-12)


# --- spool: second order driven by the saturated current -----------------------------------


def _spool_response(i_cmd: float, t_end: float, dt: float = 1e-4, nsub: int = 10):
    """x_v(t) [A] from rest under a held current, with the kernel's RK4 interval."""
    rig = paper()
    p = m.pack_rig(rig)
    x = m.equilibrium_state(rig, 0.0)
    out = [x[m.X_XV]]
    for _ in range(int(round(t_end / dt))):
        m.rk4_interval(x, i_cmd, p, dt, nsub, np.empty((5, x.size)))
        out.append(x[m.X_XV])
    return np.arange(len(out)) * dt, np.array(out)


def _second_order_step(t, wn, zeta):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), zeta < 1."""
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    decay = np.exp(-zeta * wn * t)
    return 1.0 - decay * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * t))


def test_spool_step_response_is_the_analytic_second_order():
    v = paper().valve
    i_cmd = 0.4 * v.i_rated
    t, xv = _spool_response(i_cmd, 0.03)
    expected = i_cmd * _second_order_step(t, 2 * math.pi * v.f_n, v.zeta)
    # RK4 at h = 10 us: (wn h)^4 ~ 3e-9 per unit; 1e-6 of the step leaves a wide margin
    assert np.max(np.abs(xv - expected)) < 1e-6 * i_cmd
    assert np.max(xv) > i_cmd * 1.04  # zeta = 0.7 overshoots by 4.6 %: the lag is really there


def test_spool_input_saturates_at_the_rated_current():
    v = paper().valve
    t, xv = _spool_response(3.0 * v.i_rated, 0.03)
    expected = v.i_rated * _second_order_step(t, 2 * math.pi * v.f_n, v.zeta)
    assert np.max(np.abs(xv - expected)) < 1e-6 * v.i_rated


def test_supply_lines_rest_at_the_resistive_drop():
    """Lumped hose: with the hose flow equal to the valve's supply flow and p_Sv = p_S - R q,
    the line states are at rest (continuity at the port, Eq of the inertance)."""
    rig = dataclasses.replace(paper(), supply=dataclasses.replace(paper().supply, lines=True))
    p = m.pack_rig(rig)
    sup = rig.supply
    xv, pb, pt = 3e-3, 9 * MPA, 11 * MPA
    ps, pr = sup.p_S, sup.p_R
    for _ in range(3):  # fixed point: the flows depend on the port pressures (contraction 1e-4)
        q1, q2, q3, q4 = m.valve_flows(xv, pb, pt, ps, pr, p)
        qs, qr = q1 + q4, q2 + q3
        ps, pr = sup.p_S - sup.R_hose * qs, sup.p_R + sup.R_hose * qr
    x = _state(0.0, 0.0, pb, pt, xv=xv)
    x[m.X_PSV], x[m.X_QS], x[m.X_PRV], x[m.X_QR] = ps, qs, pr, qr
    dx = np.empty(m.N_STATE)
    m.rhs(x, xv, p, dx)
    assert abs(dx[m.X_QS]) < 1e-9 * x[m.X_QS] * sup.R_hose / sup.L_hose
    assert abs(dx[m.X_QR]) < 1e-9 * x[m.X_QR] * sup.R_hose / sup.L_hose
    assert abs(dx[m.X_PSV]) < 1e-6 * x[m.X_QS] / sup.C_hose
    assert abs(dx[m.X_PRV]) < 1e-6 * x[m.X_QR] / sup.C_hose
    assert x[m.X_PSV] < sup.p_S  # the supply dips under flow


def test_port_flow_runs_from_high_to_low_pressure():
    """Through an open port the flow follows the pressure drop, across p_b = p_S (reverse
    flow into the supply port when the chamber is above supply)."""
    p = m.pack_rig(RIG)
    for xv in (-4e-3, 4e-3):
        for pb in np.linspace(1, 25, 13) * MPA:
            q1, q2, _, _ = m.valve_flows(xv, pb, 10 * MPA, PS, PR, p)
            assert np.sign(q1) == np.sign(PS - pb) * (xv - VALVE.i_null + VALVE.u1 > 0)
            assert np.sign(q2) == np.sign(pb - PR) * (-(xv - VALVE.i_null) + VALVE.u2 > 0)


def test_dahl_hysteresis_follows_dz_dx_and_stays_bounded():
    """Dahl element: dz/dt = (v - |v| z)/x_hyst, so |z| = 1 is invariant in the direction of
    motion, also in slow motion (|v| << v_eps), where a smoothed sign would push z past 1."""
    rig = dataclasses.replace(
        paper(), specimen=dataclasses.replace(paper().specimen, F_hyst=80.0, eta=0.0)
    )
    p, x_h, v_eps = m.pack_rig(rig), rig.specimen.x_hyst, rig.friction.v_eps
    dx = np.empty(m.N_STATE)
    for v in (-10 * v_eps, -0.1 * v_eps, 0.02 * v_eps, 3 * v_eps):
        for z in (-1.0, -0.3, 0.0, 0.6, 1.0):
            m.rhs(_state(0.0, v, 10 * MPA, 10 * MPA, z=z), 0.0, p, dx)
            assert dx[m.X_Z] == pytest.approx((v - abs(v) * z) / x_h, rel=1e-12, abs=1e-12)
        m.rhs(_state(0.0, v, 10 * MPA, 10 * MPA, z=math.copysign(1.0, v)), 0.0, p, dx)
        assert dx[m.X_Z] == 0.0


def test_hose_port_cannot_go_into_tension():
    """With the hose model on, a port node at zero pressure that is still being drained keeps
    dp/dt = 0 (cavitation floor); above zero the capacitance law C dp/dt = q_in - q_out holds."""
    rig = dataclasses.replace(RIG, supply=dataclasses.replace(RIG.supply, lines=True))
    p = m.pack_rig(rig)
    dx = np.empty(m.N_STATE)
    C = rig.supply.C_hose
    for p_port, expect_floor in ((0.0, True), (-1.0, True), (0.5 * MPA, False)):
        # the valve shut (critically lapped ports at x_v = 0), the hose inertia pulling oil
        # away from both port nodes at 0.1 L/s
        x = _state(0.0, 0.0, 10 * MPA, 10 * MPA, xv=-RIG.valve.i_null)
        x[m.X_PSV], x[m.X_QS] = p_port, -1e-4
        x[m.X_PRV], x[m.X_QR] = p_port, 1e-4
        flows = m.valve_flows(-RIG.valve.i_null, 10 * MPA, 10 * MPA, p_port, p_port, p)
        m.rhs(x, -RIG.valve.i_null, p, dx)
        q1, q2, q3, q4 = flows
        if expect_floor:
            assert dx[m.X_PSV] == 0.0 and dx[m.X_PRV] == 0.0
        else:
            assert dx[m.X_PSV] == pytest.approx((-1e-4 - (q1 + q4)) / C, rel=1e-12)
            assert dx[m.X_PRV] == pytest.approx(((q2 + q3) - 1e-4) / C, rel=1e-12)
            assert dx[m.X_PSV] < 0.0 and dx[m.X_PRV] < 0.0
