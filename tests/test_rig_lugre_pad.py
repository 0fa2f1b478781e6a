"""Issue 14 physics: the LuGre seal friction (presliding stiffness, steady Stribeck curve)
and the rubber pad (stiffness from geometry, rate-independent Dahl hysteresis with a loss
factor) against their closed forms, and the rig with LuGre against scipy Radau.

The friction and specimen functions tested are the kernel's own compiled ones
(``ehbench.rig.model``), driven by a prescribed motion and integrated by scipy: the closed
forms are independent of the kernel, and each check has a negative control that misses it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ehbench.rig import model as m
from ehbench.rig.params import (
    Friction,
    RigParams,
    Specimen,
    dahl_loop_area,
    hyst_force,
)
from ehbench.rig.presets import F_RATED, PAD_STRAIN_LIMIT, PAPER_PAD, RubberPad, paper
from ehbench.sim.evaluate import evaluate

FRICTION = Friction(model="lugre", F_c=30.0, F_s=45.0, v_s=1e-3, c_v=300.0, sigma0=1e6,
                    sigma1=3162.0)  # fmt: skip


def _packed(friction: Friction = FRICTION, specimen: Specimen | None = None) -> np.ndarray:
    rig = RigParams(friction=friction, specimen=specimen or Specimen())
    return m.pack_rig(rig)


def _closed_form_fss(v: float, f: Friction) -> float:
    """F_ss(v) = sgn(v) (F_c + (F_s - F_c) exp(-(v/v_s)^2)) + sigma2 v."""
    g = f.F_c + (f.F_s - f.F_c) * math.exp(-((v / f.v_s) ** 2))
    return math.copysign(g, v) + f.c_v * v


def _lugre_force_along(p: np.ndarray, x_of_t, v_of_t, t_end: float) -> tuple[float, float]:
    """(friction force, bristle z_f) at t_end for a prescribed motion from rest (z_f = 0)."""
    sol = solve_ivp(lambda t, z: [m.lugre_rate(v_of_t(t), z[0], p)], (0.0, t_end), [0.0],
                    method="Radau", rtol=1e-11, atol=1e-16)  # fmt: skip
    z = float(sol.y[0, -1])
    return m.friction_force(v_of_t(t_end), z, p), z


# --- LuGre presliding ---------------------------------------------------------------------
# A slow ramp of X = 1 um (0.1 mm/s): monotone motion from z_f = 0 gives
# z_f = (g / sigma0)(1 - exp(-sigma0 x / g)), so F / X = sigma0 (1 - sigma0 X / (2 g) + ...)
# plus the velocity terms (sigma1 dz/dt + sigma2 v, about 0.34 N here, removed below).
PRESLIDE_X = 1e-6
PRESLIDE_TOL = 0.02  # relative; observed (F - rate terms) / X / sigma0 = 0.9889 (1.1 % low)


def test_lugre_presliding_stiffness_is_sigma0():
    p = _packed()
    v = 1e-4
    t_end = PRESLIDE_X / v
    force, z = _lugre_force_along(p, lambda t: v * t, lambda t: v, t_end)
    rate_terms = FRICTION.sigma1 * m.lugre_rate(v, z, p) + FRICTION.c_v * v
    k_pre = (force - rate_terms) / PRESLIDE_X
    assert abs(k_pre / FRICTION.sigma0 - 1.0) <= PRESLIDE_TOL
    # the exact monotone-motion closed form of the bristle, g = g(v) constant
    g = FRICTION.F_c + (FRICTION.F_s - FRICTION.F_c) * math.exp(-((v / FRICTION.v_s) ** 2))
    z_exact = g / FRICTION.sigma0 * (1.0 - math.exp(-FRICTION.sigma0 * PRESLIDE_X / g))
    assert abs(z / z_exact - 1.0) <= 1e-6
    # negative control: the tanh model has no presliding stiffness (force set by v, not x)
    p_tanh = _packed(dataclasses.replace(FRICTION, model="tanh"))
    f_tanh = m.friction_force(v, 0.0, p_tanh)
    assert abs(f_tanh / PRESLIDE_X / FRICTION.sigma0 - 1.0) > 1.0


def test_lugre_presliding_stiffness_follows_sigma0():
    """The same ramp with sigma0 x 10 (X scaled down to keep sigma0 X / g the same)."""
    f = dataclasses.replace(FRICTION, sigma0=1e7)
    p = _packed(f)
    v, x = 1e-5, PRESLIDE_X / 10
    force, z = _lugre_force_along(p, lambda t: v * t, lambda t: v, x / v)
    k_pre = (force - f.sigma1 * m.lugre_rate(v, z, p) - f.c_v * v) / x
    assert abs(k_pre / f.sigma0 - 1.0) <= PRESLIDE_TOL
    assert abs(k_pre / FRICTION.sigma0 - 1.0) > 5.0  # not the old sigma0


# --- LuGre steady Stribeck curve ----------------------------------------------------------
SPEEDS = (-0.05, -3e-3, -1e-3, -3e-4, 1e-4, 5e-4, 1e-3, 2e-3, 1e-2, 0.1)
STRIBECK_TOL = 1e-6  # relative; observed 1.0e-8 (settled bristles, Radau at rtol 1e-11)


def _steady_friction(v: float, p: np.ndarray) -> float:
    """Friction at constant v after the bristles settle (20 of their time constants)."""
    g = m.stribeck_level(v, p)
    tau = g / (p[m.P_SIG0] * abs(v))
    force, _ = _lugre_force_along(p, lambda t: v * t, lambda t: v, 20 * tau)
    return force


def test_lugre_steady_friction_is_the_stribeck_curve():
    p = _packed()
    for v in SPEEDS:
        got, want = _steady_friction(v, p), _closed_form_fss(v, FRICTION)
        assert abs(got - want) <= STRIBECK_TOL * abs(want), (v, got, want)
    # negative control: the curve of a Stribeck velocity twice as large misses at v = v_s
    other = dataclasses.replace(FRICTION, v_s=2e-3)
    got = _steady_friction(1e-3, p)
    assert abs(got - _closed_form_fss(1e-3, other)) > 100 * STRIBECK_TOL * abs(got)
    # the curve has the Stribeck dip: F_s near rest, F_c + sigma2 v well above v_s
    assert _steady_friction(1e-4, p) > 44.0 and abs(_steady_friction(0.1, p) - 60.0) < 1e-4


# --- rubber pad: stiffness from geometry --------------------------------------------------


def test_pad_stiffness_from_geometry():
    """E_c = E (1 + 2 k S^2), S = a / (4 t), K_s = E_c a^2 / t, by hand for the two
    examples of the rig notes and the preset's pad; the preset's K_s is the pad's."""
    small = RubberPad(E=4e6, k=0.7, a=0.05, t=0.0125)  # S = 1: E_c = 4 x 2.4 = 9.6 MPa
    assert small.S == pytest.approx(1.0) and small.K_s == pytest.approx(9.6e6 * 2.5e-3 / 0.0125)
    big = RubberPad(E=3e6, k=0.7, a=0.1, t=0.01)  # S = 2.5: E_c = 3 x 9.75 = 29.25 MPa
    assert big.K_s == pytest.approx(29.25e6 * 0.01 / 0.01)
    assert 0.5e6 <= PAPER_PAD.K_s <= 30e6  # inside the rig notes' range
    assert paper().specimen.K_s == pytest.approx(PAPER_PAD.K_s, rel=1e-12)


def test_pad_side_is_the_smallest_meeting_the_strain_rule():
    """Criterion 2 of docs/calibration.md: the smallest side in 5 mm steps whose strain at
    the rated force is <= 10 %."""
    assert PAPER_PAD.strain(F_RATED) <= PAD_STRAIN_LIMIT
    smaller = dataclasses.replace(PAPER_PAD, a=PAPER_PAD.a - 0.005)
    assert smaller.strain(F_RATED) > PAD_STRAIN_LIMIT


# --- rubber pad: rate-independent hysteresis ----------------------------------------------
LOOP_TOL = 5e-3  # relative; observed 1.5e-8 at 2 x_h, 1.3e-3 at 0.5 x_h (trapezoid, 4000/cycle)


def _loop_area(spec: Specimen, X: float, freq: float) -> float:
    """Area of the third cycle of F_L(x) under x = X sin(2 pi f t), from z = 0 at x = 0."""
    p = _packed(specimen=spec)
    w = 2 * math.pi * freq
    t_end = 3.0 / freq
    sol = solve_ivp(lambda t, z: [m.dahl_rate(X * w * math.cos(w * t), z[0], p)], (0.0, t_end),
                    [0.0], method="Radau", rtol=1e-10, atol=1e-12, dense_output=True)  # fmt: skip
    t = np.linspace(2.0 / freq, t_end, 4001)
    x, v, z = X * np.sin(w * t), X * w * np.cos(w * t), sol.sol(t)[0]
    f = np.array([m.specimen_force(xi, vi, zi, p) for xi, vi, zi in zip(x, v, z, strict=True)])
    return float(np.trapezoid(f * v, t))  # closed loop: the integral of F dx


def test_pad_loop_area_is_pi_eta_ks_x2_at_the_design_amplitude():
    spec = Specimen(K_s=PAPER_PAD.K_s, c_s=0.0, x_hyst=1e-4, eta=0.1)
    X = 2 * spec.x_hyst
    want = math.pi * spec.eta * spec.K_s * X * X
    slow = _loop_area(spec, X, 0.5)
    assert abs(slow / want - 1.0) <= LOOP_TOL
    # rate independent: the same loop at 50 Hz
    assert abs(_loop_area(spec, X, 50.0) / slow - 1.0) <= LOOP_TOL
    # negative control: a viscous c_s giving the same loss at 0.5 Hz is rate dependent
    c = spec.eta * spec.K_s / (2 * math.pi * 0.5)
    visc = Specimen(K_s=spec.K_s, c_s=c)
    assert abs(_loop_area(visc, X, 0.5) / want - 1.0) <= LOOP_TOL
    assert _loop_area(visc, X, 50.0) / want > 50.0


def test_pad_loop_area_follows_the_dahl_closed_form_at_other_amplitudes():
    """4 F_h (X - x_h tanh(X / x_h)): eta(X) peaks near 1.6 x_h; 0.1 x_h is nearly elastic."""
    spec = Specimen(K_s=PAPER_PAD.K_s, c_s=0.0, x_hyst=1e-4, eta=0.1)
    f_h = hyst_force(spec.eta, spec.K_s, spec.x_hyst)
    assert spec.F_hyst_eff == pytest.approx(f_h)
    for a in (0.5, 1.0, 4.0):
        X = a * spec.x_hyst
        want = dahl_loop_area(f_h, spec.x_hyst, X)
        assert abs(_loop_area(spec, X, 0.5) / want - 1.0) <= LOOP_TOL, a
    # negative control: pi eta K_s X^2 at 4 x_h is not the Dahl loop (eta falls with X)
    X = 4 * spec.x_hyst
    assert _loop_area(spec, X, 0.5) / (math.pi * spec.eta * spec.K_s * X * X) < 0.9


def test_eta_and_f_hyst_are_exclusive():
    with pytest.raises(ValueError, match="eta"):
        Specimen(eta=0.1, F_hyst=10.0)


# --- the rig with LuGre against scipy Radau -----------------------------------------------
# max |F_rk4 - F_radau| over 0.25 s of the nominal step, RK4 at 10 substeps (h = 0.1 ms):
# observed 9.5e-7 N at the preset's sigma0 = 1e6 N/m, 1.5e-4 N at 1e7 N/m and 0.022 N at
# 1e8 N/m (where rk4_interval splits the substeps on the bristle bound; without the split
# 13.9 N); with one substep per sample 0.013 N, 0.35 N and a non-finite state.
RIG_TRACE_TOL = 5e-3  # [N]
STIFF_TRACE_TOL = 0.05  # [N]
VERY_STIFF_TRACE_TOL = 0.1  # [N]


def _short(case, **rig_friction):
    fr = dataclasses.replace(case.rig.friction, model="lugre", **rig_friction)
    rig = dataclasses.replace(case.rig, friction=fr)
    return dataclasses.replace(case, rig=rig, sim=dataclasses.replace(case.sim, duration=0.25))


@pytest.mark.parametrize(
    ("sigma0", "tol"), [(None, RIG_TRACE_TOL), (1e7, STIFF_TRACE_TOL), (1e8, VERY_STIFF_TRACE_TOL)]
)
def test_rig_with_lugre_matches_radau(nominal_case, sigma0, tol):
    kw = {} if sigma0 is None else {"sigma0": sigma0, "sigma1": math.sqrt(sigma0 * 10.0)}
    case = _short(nominal_case, **kw)
    traj, _ = evaluate(case)
    ref_sim = dataclasses.replace(case.sim, integrator="reference")
    ref, _ = evaluate(dataclasses.replace(case, sim=ref_sim))
    assert traj.ok and ref.ok
    dev = float(np.max(np.abs(traj["F"] - ref["F"])))
    assert dev <= tol, dev
    # negative control: one substep per sample misses the same reference
    coarse, _ = evaluate(dataclasses.replace(case, sim=dataclasses.replace(case.sim, substeps=1)))
    assert not coarse.ok or float(np.max(np.abs(coarse["F"] - ref["F"]))) > tol
