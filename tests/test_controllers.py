"""Tests of the comparison controllers: PID, LSFI, SMC, load-pressure and load-force NLC."""

import copy
import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from ehbench.control import CONTROLLERS, DesignContext, lsfi, nlc, nlc_lf, nlc_pl, pid, smc
from ehbench.control.linearise import least_controllable_mode, operating_point
from ehbench.control.model import PlantModel
from ehbench.reference import Pulse
from ehbench.rig import model as rm
from ehbench.rig.presets import ideal
from ehbench.rig.sensors import initial_io, pack_sensors
from ehbench.rig.signals import N_SIGNALS, Y_DFD, Y_FD, Y_FL, Y_PB, Y_PT, Y_TS, Y_V, Y_X
from ehbench.sim.evaluate import evaluate
from ehbench.sim.simulate import CHANNELS, N_CH, closed_loop, simulate
from ehbench.study.spec import build_case

BASE_DOC: dict[str, Any] = {
    "rig": {"preset": "paper"},
    "controller": {"kind": "nlc"},
    "reference": {"kind": "pulse", "F0": "0 N", "F1": "2 kN", "t_on": "0.05 s",
                  "t_off": "0.2 s", "T": "0.02 s"},
    "sim": {"Ts": "1 ms", "duration": "0.3 s"},
}  # fmt: skip
#: Kinds whose reference is not a force (position_pi reads the reference in metres).
REFERENCE_FOR = {"position_pi": {"kind": "pulse", "F0": 0.0, "F1": 0.001, "t_on": 0.05,
                                 "t_off": 0.2, "T": 0.02}}  # fmt: skip


def _y(x=0.0, v=0.0, pb=1.2e7, pt=9.0e6, fl=0.0, fd=0.0, dfd=0.0, ts=1e-3):
    y = np.zeros(N_SIGNALS)
    y[Y_X], y[Y_V], y[Y_PB], y[Y_PT], y[Y_FL], y[Y_FD], y[Y_DFD], y[Y_TS] = (
        x, v, pb, pt, fl, fd, dfd, ts)  # fmt: skip
    return y


# --- the registry ------------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_every_registry_entry_builds_from_a_spec_and_runs(kind):
    doc = copy.deepcopy(BASE_DOC)
    doc["controller"] = {"kind": kind}
    if kind in REFERENCE_FOR:
        doc["reference"] = dict(REFERENCE_FOR[kind])
    case = build_case(doc)
    assert isinstance(case.controller, CONTROLLERS[kind].params_cls)
    traj = simulate(case)
    assert traj.status == "ok"
    assert traj.data.shape[0] == traj.n_planned
    assert np.all(np.isfinite(traj["i_cmd"]))


def test_registry_ids_are_unique():
    ids = [e.kind_id for e in CONTROLLERS.values()]
    assert len(ids) == len(set(ids))


# --- PID ---------------------------------------------------------------------------------


def _disturbed_case(Ki: float):
    """A 3 kN step on the paper rig with a flow disturbance and a specimen preload.

    A pressure-force loop needs a steady current only to supply leakage; 4x the internal
    leakage plus external leakage from both chambers make that current about 2 mA, so a
    loop without integral action keeps an error near i_leak/Kp (hundreds of N)."""
    doc = copy.deepcopy(BASE_DOC)
    doc["rig"] = {"preset": "paper", "actuator": {"C_L": 2e-12, "C_Le": 1e-12},
                  "specimen": {"x_s0": "2 mm"}}  # fmt: skip
    doc["controller"] = {"kind": "pid", "Ki": Ki}
    doc["reference"] = {"kind": "smooth_step", "F0": 0.0, "F1": 3000.0, "t0": 0.05, "T": 0.02}
    doc["sim"] = {"duration": 0.5}
    return build_case(doc)


def test_pid_removes_the_steady_state_error_under_a_constant_disturbance():
    traj, m = evaluate(_disturbed_case(Ki=pid.PIDParams().Ki))
    assert traj.status == "ok"
    assert abs(m["steady_state_error_N"]) <= 0.001 * 3000.0  # 0.1 % of the step
    # the same gains without integral action leave the disturbance's error
    traj_pd, m_pd = evaluate(_disturbed_case(Ki=0.0))
    assert traj_pd.status == "ok"
    assert abs(m_pd["steady_state_error_N"]) >= 100.0


def test_pid_anti_windup_freezes_the_integral_while_saturated():
    prm = pid.PIDParams(Kp=1e-5, Ki=1e-2, Kd=0.0, model=PlantModel(i_rated=0.01))
    cp, cs = pid.pack(prm), pid.initial_state(prm)
    y = _y(pb=1.0e7, pt=1.0e7, fd=5000.0)  # e = 5 kN: Kp e = 50 mA > 10 mA
    out = [pid.step(cp, cs, y) for _ in range(200)]
    assert np.allclose(out, 0.01)
    frozen = cs[pid.S_INT]
    assert frozen <= 1e-2 * 1e-3 * 5000.0  # at most the first sample's increment
    y[Y_FD] = -10.0  # error reverses: the integral moves again at once
    pid.step(cp, cs, y)
    assert cs[pid.S_INT] < frozen


def test_pid_filtered_derivative_of_a_ramp_converges_to_kd_times_slope():
    tau, ts, slope = 2e-3, 1e-3, 1.0e5  # error ramp [N/s]
    prm = pid.PIDParams(Kp=0.0, Ki=0.0, Kd=1e-8, tau_d=tau)
    cp, cs = pid.pack(prm), pid.initial_state(prm)
    for k in range(100):
        out = pid.step(cp, cs, _y(pb=1.0e7, pt=1.0e7, fd=slope * k * ts, ts=ts))
    assert out == pytest.approx(1e-8 * slope, rel=1e-9)


# --- LSFI --------------------------------------------------------------------------------

LSFI_CASES = {
    "default": (lsfi.LSFIParams(), 1500.0),
    "fast": (lsfi.LSFIParams(wn=(400.0, 900.0), zeta=(0.5, 1.3)), 1500.0),
    "asymmetric": (lsfi.LSFIParams(wn=(150.0, 1000.0), zeta=(0.8, 0.3),
                                   model=PlantModel(A_t=4.0e-4, K_s=1.5e6)), -800.0),
}  # fmt: skip


def _ctx(F_mean: float) -> DesignContext:
    return DesignContext(Pulse(F0=F_mean - 500.0, F1=F_mean + 500.0, t_on=0.1, t_off=0.3,
                               T=0.02), 1e-3)  # fmt: skip


@pytest.mark.parametrize("name", LSFI_CASES)
def test_lsfi_closed_loop_eigenvalues_are_the_design_poles(name):
    params, F = LSFI_CASES[name]
    lm, K = lsfi.design(params, _ctx(F))
    assert lm.op.F == pytest.approx(F)
    closed = np.linalg.eigvals(lm.A - lm.B @ K[None, :])
    kept, _ = least_controllable_mode(lm.A, lm.B)
    wanted = np.array([*lsfi.design_poles(params), kept])
    for p in wanted:  # each wanted pole matched by a distinct closed-loop eigenvalue
        j = int(np.argmin(np.abs(closed - p)))
        assert abs(closed[j] - p) <= 1e-6 * abs(p), (p, closed)
        closed = np.delete(closed, j)


def test_lsfi_does_not_feed_back_the_kept_mode():
    params, F = LSFI_CASES["default"]
    lm, K = lsfi.design(params, _ctx(F))
    kept, _ = least_controllable_mode(lm.A, lm.B)
    ev, right = np.linalg.eig(lm.A)
    v = np.real(right[:, np.argmin(np.abs(ev - kept))])
    assert abs(K @ v) <= 1e-9 * np.sum(np.abs(K * v))


def test_lsfi_gain_scale_multiplies_the_designed_gains():
    """gain_scale (the tuner's gain-margin check) scales K and nothing else; the closed
    loop then no longer has the design poles."""
    params, F = LSFI_CASES["default"]
    lm, K = lsfi.design(params, _ctx(F))
    lm2, K2 = lsfi.design(dataclasses.replace(params, gain_scale=2.0), _ctx(F))
    assert np.array_equal(lm2.A, lm.A)
    assert np.allclose(K2, 2.0 * K, rtol=1e-12, atol=0.0)
    closed = np.linalg.eigvals(lm.A - lm.B @ K2[None, :])
    p0 = lsfi.design_poles(params)[0]
    assert np.min(np.abs(closed - p0)) > 1e-3 * abs(p0)


def test_lsfi_hydraulic_pair_is_the_oil_column_on_the_specimen():
    """Independent estimate: wn ~ sqrt((K_s + K_h)/m_p), K_h = beta_e A^2 (1/V_b + 1/V_t);
    the damping is small (specimen damper and friction only)."""
    m = PlantModel()
    lm = lsfi.design_model(m, _ctx(1500.0))
    wn, zeta = lsfi.hydraulic_pair(lm)
    k_h = m.beta_e * m.A_b**2 * (1 / m.V_b + 1 / m.V_t)
    assert wn == pytest.approx(math.sqrt((m.K_s + k_h) / m.m_p), rel=0.01)
    assert 0.0 < zeta < 0.2


def test_lsfi_lqr_gains_satisfy_kalmans_return_difference_inequality():
    """An LQR loop (single input, R > 0) has |1 + K (jwI - A)^-1 B| >= 1 at every frequency,
    an optimality property independent of how the Riccati equation was solved."""
    params = lsfi.LSFIParams(design="lqr", q_diag=(1e6, 0.0, 0.0, 0.0, 1e-2), r=1e4)
    lm, K = lsfi.design(params, _ctx(1500.0))
    assert np.all(np.linalg.eigvals(lm.A - lm.B @ K[None, :]).real < 0)
    eye = np.eye(5)
    for w in np.logspace(-1, 5, 200):
        loop = K @ np.linalg.solve(1j * w * eye - lm.A, lm.B[:, 0])
        assert abs(1.0 + loop) >= 1.0 - 1e-9


def test_lsfi_kernel_applies_u_equal_to_i_op_minus_K_x():
    params, F = LSFI_CASES["asymmetric"]
    ctx = _ctx(F)
    lm, K = lsfi.design(params, ctx)
    cp = lsfi.pack(params, ctx)
    cs = np.array([0.37])
    dev = np.array([2e-4, 3e-3, 2.0e5, -1.5e5, 0.37])
    op = lm.op
    y = _y(x=op.x_p + dev[0], v=dev[1], pb=op.p_b + dev[2], pt=op.p_t + dev[3], fd=F)
    u = lsfi.step(cp, cs, y)
    assert u == pytest.approx(op.i - K @ dev + params.model.i_off, rel=1e-9, abs=1e-12)


def test_lsfi_start_is_bumpless_at_the_models_rest_state():
    params = lsfi.LSFIParams()
    ctx = _ctx(1500.0)  # F_d(0) near 1000 N
    cp, cs = lsfi.pack(params, ctx), lsfi.initial_state(params, ctx)
    f0 = ctx.reference.initial_force()
    rest = operating_point(params.model, f0)
    y = _y(x=rest.x_p, v=0.0, pb=rest.p_b, pt=rest.p_t, fd=f0)
    assert lsfi.step(cp, cs, y) == pytest.approx(rest.i, rel=1e-9)


@pytest.mark.parametrize(
    ("fields", "key"),
    [({"zeta": (1.0, 0.3)}, "zeta"), ({"wn": (100.0,)}, "wn"), ({"design": "h2"}, "design"),
     ({"q_diag": (1.0, 1.0)}, "q_diag")],
)  # fmt: skip
def test_lsfi_rejects_bad_designs(fields, key):
    with pytest.raises(ValueError, match=f"^{key}:"):
        lsfi.LSFIParams(**fields)


# --- SMC ---------------------------------------------------------------------------------


def _random_states(rng, n, model, s_max):
    """Signal vectors with |S| <= s_max (S = F_m - F_d) and random previous signs."""
    for _ in range(n):
        pb, pt = rng.uniform(0.05, 0.95, 2) * model.p_S
        f = model.A_b * pb - model.A_t * pt
        y = _y(x=rng.uniform(-0.04, 0.04), v=rng.uniform(-0.2, 0.2), pb=pb, pt=pt,
               fd=f - rng.uniform(-s_max, s_max), dfd=rng.uniform(-1e5, 1e5))  # fmt: skip
        yield y, rng.choice([-1.0, 1.0])


@pytest.mark.parametrize("gain", ["given", "bounds"])
def test_smc_inside_the_layer_is_exactly_the_nlc(gain):
    rng = np.random.default_rng(1)
    prm = smc.SMCParams(Phi=150.0, gain=gain, K=9.0e4, delta_g=1.4, delta_f=3e4, eta=1e4)
    cp_s = smc.pack(prm)
    for y, sign in _random_states(rng, 300, prm.model, prm.Phi):
        k = smc.gain(cp_s, y)  # given: K; bounds: Eq (38) at this state
        cp_n = nlc.pack(nlc.NLCParams(k_o=k / prm.Phi, model=prm.model))
        cs_s, cs_n = np.array([sign]), np.array([sign])
        assert smc.step(cp_s, cs_s, y) == nlc.step(cp_n, cs_n, y)
        assert cs_s[0] == cs_n[0]


def test_smc_outside_the_layer_switches_with_gain_K():
    rng = np.random.default_rng(2)
    prm = smc.SMCParams(Phi=50.0, K=6.0e4, model=PlantModel(i_rated=10.0))
    cp = smc.pack(prm)
    for y, sign in _random_states(rng, 100, prm.model, 2000.0):
        s = prm.model.A_b * y[Y_PB] - prm.model.A_t * y[Y_PT] - y[Y_FD]
        if abs(s) <= prm.Phi:
            continue
        f = nlc.f_F(cp, y[Y_X], y[Y_V], y[Y_PB], y[Y_PT])
        g = nlc.g_F(cp, y[Y_X], y[Y_PB], y[Y_PT], sign)
        expected = (y[Y_DFD] - prm.K * np.sign(s) - f) / g
        assert smc.step(cp, np.array([sign]), y) == pytest.approx(expected, rel=1e-12)


def test_smc_bound_gain_is_eq_38():
    prm = smc.SMCParams(gain="bounds", delta_g=1.3, delta_f=2e4, eta=5e3)
    cp = smc.pack(prm)
    y = _y(x=0.002, v=0.05, dfd=4e4)
    f_hat = nlc.f_F(cp, y[Y_X], y[Y_V], y[Y_PB], y[Y_PT])
    expected = 1.3 * (5e3 + 2e4) + 0.3 * abs(4e4 - f_hat)
    assert smc.gain(cp, y) == pytest.approx(expected, rel=1e-12)
    assert smc.bound_gain(1.3, 2e4, 5e3, 4e4 - f_hat) == pytest.approx(expected, rel=1e-12)


def _reach(params: smc.SMCParams, F1: float, Ts: float = 5e-5, duration: float = 0.03):
    """Run the SMC on the ideal rig from rest at 0 N with the reference held at F1 (so
    S(0) = -F1); returns time [s], S [N], and the true |f_F - f_F_hat| [N/s]."""
    rig = ideal()
    n = int(round(duration / Ts)) + 1
    x = rm.equilibrium_state(rig, 0.0)
    p, sens, io = rm.pack_rig(rig), pack_sensors(rig.sensors, Ts), initial_io(x)
    out = np.full((n, N_CH), np.nan)
    fd, dfd = np.full(n, F1), np.zeros(n)
    code, rows = closed_loop(x, p, sens, io, CONTROLLERS["smc"].kind_id, smc.pack(params),
                             smc.initial_state(params), fd, dfd, Ts, 4, 0, 0, out)  # fmt: skip
    assert code == 0 and rows == n
    col = {c: out[:, j] for j, c in enumerate(CHANNELS)}
    a = rig.actuator
    vb, vt = a.V_b + a.A_b * col["x_p"], a.V_t - a.A_t * col["x_p"]
    df = (
        a.beta_e
        * (a.C_L - params.model.C_L)
        * (col["p_t"] - col["p_b"])
        * (a.A_b / vb + a.A_t / vt)
    )
    return col["t"], col["F_m"] - F1, np.abs(df)


def _mismatched(rig, cv_ratio: float) -> PlantModel:
    """The ideal rig's values with the valve gain divided by cv_ratio and no leakage."""
    a, v, s = rig.actuator, rig.valve, rig.supply
    return PlantModel(beta_e=a.beta_e, Cv=v.Cv1 / cv_ratio, C_L=0.0, p_S=s.p_S, p_R=s.p_R,
                      A_b=a.A_b, A_t=a.A_t, V_b=a.V_b, V_t=a.V_t, i_rated=0.05)  # fmt: skip


def test_smc_reaches_the_layer_within_the_time_bound_under_bounded_mismatch():
    """True/model input gain ratio 1.3 inside delta_g = 1.5; drift error from the model's
    missing leakage inside delta_f (checked on the run); eta = 2e5 N/s."""
    rig = ideal()
    prm = smc.SMCParams(Phi=100.0, gain="bounds", delta_g=1.5, delta_f=3e4, eta=2e5,
                        model=_mismatched(rig, 1.3))  # fmt: skip
    t, S, df = _reach(prm, F1=1000.0)
    assert np.max(df) <= prm.delta_f  # the mismatch stayed inside its bound
    assert abs(S[0]) == pytest.approx(1000.0)
    inside = np.flatnonzero(np.abs(S) <= prm.Phi)
    assert inside.size and t[inside[0]] <= abs(S[0]) / prm.eta
    # outside the layer every sample approaches it at least at the rate eta
    out = np.abs(S[:-1]) > prm.Phi
    rate = np.sign(S[:-1]) * np.diff(S) / np.diff(t)
    assert np.all(rate[out] <= -prm.eta)
    assert np.max(np.abs(S[inside[0] :])) <= prm.Phi  # and it stays in the layer


def test_smc_reaching_check_fails_for_a_gain_below_the_bound():
    """The same check with a given K below eta + delta_f: the layer is reached late."""
    rig = ideal()
    prm = smc.SMCParams(Phi=100.0, gain="given", K=1.0e5, eta=2e5, model=_mismatched(rig, 1.0))
    t, S, _ = _reach(prm, F1=1000.0)
    inside = np.flatnonzero(np.abs(S) <= prm.Phi)
    assert t[inside[0]] > abs(S[0]) / prm.eta


def test_default_smc_is_the_nominal_nlc_on_the_nominal_run(nominal_case):
    """Phi = 200 N holds the nominal NLC's largest error, so K/Phi = 750 1/s reproduces it."""
    smc_case = dataclasses.replace(
        nominal_case,
        controller_kind="smc",
        controller=smc.SMCParams(model=nominal_case.controller.model),
    )
    a, b = simulate(nominal_case), simulate(smc_case)
    assert np.max(np.abs(a["F_m"] - a["F_d"])) < smc.SMCParams().Phi
    assert np.array_equal(a["i_cmd"], b["i_cmd"])


# --- load-pressure NLC -------------------------------------------------------------------


def _pl_states(rng, n, model, on_line=True):
    for _ in range(n):
        p_l = rng.uniform(-0.9, 0.9) * (model.p_S - model.p_R)
        off = 0.0 if on_line else rng.uniform(0.5e6, 2.0e6)
        pb = 0.5 * (model.p_S + model.p_R + p_l) - off  # Eqs (28)-(29) when off = 0
        pt = 0.5 * (model.p_S + model.p_R - p_l) - off
        f = model.A_b * (pb - pt)
        y = _y(x=rng.uniform(-0.04, 0.04), v=rng.uniform(-0.2, 0.2), pb=pb, pt=pt,
               fd=f + rng.uniform(-300, 300), dfd=rng.uniform(-1e5, 1e5))  # fmt: skip
        yield y, rng.choice([-1.0, 1.0])


def test_load_pressure_nlc_equals_the_general_nlc_on_eqs_28_29():
    rng = np.random.default_rng(3)
    model = PlantModel(i_rated=10.0)  # symmetric, one Cv (matched ports); no clipping
    cp_pl = nlc_pl.pack(nlc_pl.NLCPLParams(k_o=900.0, model=model))
    cp_n = nlc.pack(nlc.NLCParams(k_o=900.0, model=model))
    for y, sign in _pl_states(rng, 500, model):
        cs_pl, cs_n = np.array([sign]), np.array([sign])
        i_pl, i_n = nlc_pl.step(cp_pl, cs_pl, y), nlc.step(cp_n, cs_n, y)
        assert i_pl == pytest.approx(i_n, rel=1e-9, abs=1e-12)
        assert cs_pl[0] == cs_n[0]


def test_load_pressure_nlc_differs_off_eqs_28_29():
    """Off the p_b + p_t = p_S + p_R line the load-pressure form is an approximation."""
    rng = np.random.default_rng(4)
    model = PlantModel(i_rated=10.0)
    cp_pl = nlc_pl.pack(nlc_pl.NLCPLParams(model=model))
    cp_n = nlc.pack(nlc.NLCParams(model=model))
    rel = [abs(nlc_pl.step(cp_pl, np.array([s]), y) / nlc.step(cp_n, np.array([s]), y) - 1)
           for y, s in _pl_states(rng, 50, model, on_line=False)]  # fmt: skip
    assert np.median(rel) > 1e-3


def test_load_pressure_nlc_rejects_an_asymmetric_model():
    doc = copy.deepcopy(BASE_DOC)
    doc["controller"] = {"kind": "nlc_pl", "model": {"A_t": 4.0e-4}}
    with pytest.raises(ValueError, match=r"^controller\.model\.A_t:"):
        build_case(doc)


# --- load-force NLC ----------------------------------------------------------------------


def test_load_force_nlc_holds_the_specimen_force_and_the_pressure_force_carries_m_g():
    """In the hold, F_L = F_d and F_p - F_L = m_p g (Eq 23 at rest): an independent check.
    The tanh friction model, whose force vanishes at rest: the LuGre seal's presliding
    holds part of the load at rest (33 N here), which Eq (23) does not contain."""
    doc = copy.deepcopy(BASE_DOC)
    doc["rig"] = {"preset": "paper", "friction": {"model": "tanh"}}
    doc["controller"] = {"kind": "nlc_lf"}
    doc["reference"] = {"kind": "smooth_step", "F0": 0.0, "F1": 2000.0, "t0": 0.05, "T": 0.02}
    doc["sim"] = {"duration": 0.4}
    case = build_case(doc)
    traj = simulate(case)
    assert traj.status == "ok"
    hold = traj["t"] >= 0.3
    m_g = case.rig.actuator.m_p * case.rig.actuator.g
    assert np.max(np.abs(traj["F_L"][hold] - 2000.0)) <= 10.0
    assert np.mean(traj["F"][hold] - traj["F_L"][hold]) == pytest.approx(m_g, abs=1.0)


def test_load_force_friction_estimate_derivative():
    cp = nlc_lf.pack(nlc_lf.NLCLFParams())
    for v in (-0.02, -1e-3, 0.0, 2e-3, 0.05):
        h = 1e-7
        f_plus, _ = nlc_lf.friction_estimate(cp, v + h)
        f_minus, _ = nlc_lf.friction_estimate(cp, v - h)
        _, d = nlc_lf.friction_estimate(cp, v)
        assert d == pytest.approx((f_plus - f_minus) / (2 * h), rel=1e-6)


def test_load_force_nlc_lvdt_acceleration_estimate_of_a_velocity_ramp():
    """With a velocity ramp of slope a the 'lvdt' estimate converges to a, the jerk to 0."""
    prm = nlc_lf.NLCLFParams(model=PlantModel(F_c=0.0, c_v=0.0), tau_f=2e-3)
    cp, cs = nlc_lf.pack(prm), nlc_lf.initial_state(prm)
    a, ts = 3.0, 1e-3
    for k in range(200):
        nlc_lf.inertia_friction_rate(cp, cs, _y(v=a * k * ts, ts=ts))
    assert cs[nlc_lf.S_ACC] == pytest.approx(a, rel=1e-9)
    assert abs(cs[nlc_lf.S_JERK]) <= 1e-6
