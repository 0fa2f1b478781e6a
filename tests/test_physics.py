"""Closed-loop physics against independent results: the NLC's error dynamics (Eq 21), the oil
volume terms of Eqs (1)-(2) (V(x_p), areas, beta; the balance of independently computed
flows is tests/test_oil_balance.py), steady-state offsets, and the stop conditions."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ehbench.control.nlc import NLCParams
from ehbench.reference import Blocks
from ehbench.rig import model as m
from ehbench.rig.presets import ideal
from ehbench.sim.case import Case, SimSettings
from ehbench.sim.evaluate import evaluate
from ehbench.sim.simulate import STATUS, simulate

# --- Eq (21): an ideal plant under the NLC follows de/dt = -k_o e ---------------------------

TS_FINE = 1e-5  # [s]; the ZOH error of the sampled loop is O(k_o Ts), 0.4 % here (measured)
EXP_TOL = 0.02  # the 2 %: max_k |e_k - e_1 exp(-k_o (t_k - t_1))| / |e_1|


def _jump_case(rig, model, k_o: float, levels: tuple[float, float]) -> Case:
    """A reference that jumps between two samples: a tanh step at Ts/2 with T = Ts/1000, so
    F_d(t_0) = levels[0], F_d(t_k >= t_1) = levels[1] and dF_d/dt = 0 at every sample (the
    sech^2 of +-500 underflows). The run starts in equilibrium at levels[0], so e(t_1) is the
    whole jump; it covers 8 time constants 1/k_o."""
    ref = Blocks(levels=levels, times=(TS_FINE / 2,), T=TS_FINE / 1000)
    sim = SimSettings(Ts=TS_FINE, duration=8.0 / k_o, substeps=2, seed=0)
    ctl = NLCParams(k_o=k_o, model=model)
    return Case(rig=rig, controller_kind="nlc", controller=ctl, reference_kind="blocks",
                reference=ref, sim=sim)  # fmt: skip


def _exp_deviation(traj, k_o: float) -> tuple[float, float]:
    """(max |e - e_1 exp(-k_o (t - t_1))| / |e_1| over samples k >= 1, e_1) [-, N]."""
    t, e = traj["t"][1:], (traj["F"] - traj["F_d"])[1:]
    model = e[0] * np.exp(-k_o * (t - t[0]))
    return float(np.max(np.abs(e - model)) / abs(e[0])), float(e[0])


@pytest.mark.parametrize("k_o", [750.0, 1500.0])
@pytest.mark.parametrize("levels", [(1000.0, 2500.0), (2000.0, -500.0)], ids=["up", "down"])
def test_ideal_nlc_error_decays_as_exp_minus_ko_t(k_o, levels, matched_model):
    rig = ideal()
    traj = simulate(_jump_case(rig, matched_model(rig), k_o, levels))
    assert traj.ok, traj.status
    dev, e1 = _exp_deviation(traj, k_o)
    assert e1 == pytest.approx(levels[0] - levels[1], rel=1e-9)  # nothing moved before t_1
    assert dev < EXP_TOL, f"max deviation from e0 exp(-k_o t): {100 * dev:.3f} % of e0"


def test_ideal_nlc_with_a_compensated_null_offset(matched_model):
    """A spool null offset x_v,off known to the controller as i_v,off (Eq 10) changes nothing."""
    rig = ideal()
    rig = dataclasses.replace(rig, valve=dataclasses.replace(rig.valve, i_null=2e-3))
    model = matched_model(rig)
    assert model.i_off == 2e-3
    dev, _ = _exp_deviation(simulate(_jump_case(rig, model, 750.0, (1000.0, 2500.0))), 750.0)
    assert dev < EXP_TOL


def test_exp_check_detects_a_gain_error(matched_model):
    """The same measure on a controller whose Cv is 15 % high (g_F too large, so the error
    decays as exp(-k_o t / 1.15)) exceeds the tolerance: the check can fail."""
    rig = ideal()
    model = dataclasses.replace(matched_model(rig), Cv=1.15 * rig.valve.Cv1)
    dev, _ = _exp_deviation(simulate(_jump_case(rig, model, 750.0, (1000.0, 2500.0))), 750.0)
    assert dev > EXP_TOL


# --- Eqs (1)-(2): the volume terms against the kernel's carried inflow ----------------------

BALANCE_TOL = 1e-7  # relative to max |Q|; trapezoid error at h = 0.1 ms measured near 3e-10


def _replay_substeps(case: Case, traj) -> np.ndarray:
    """States at every RK4 substep, from the recorded applied current (ZOH), with the same
    kernel step the compiled loop uses; rows k * substeps are the recorded samples."""
    p = m.pack_rig(case.rig)
    x = m.equilibrium_state(case.rig, float(traj["F_d"][0]))
    n, h = case.sim.substeps, case.sim.Ts / case.sim.substeps
    rows = [x.copy()]
    for i_k in traj["i"][:-1]:
        for _ in range(n):
            m.rk4_interval(x, float(i_k), p, h, 1, np.empty((5, x.size)))
            rows.append(x.copy())
    return np.array(rows)


def _cumtrapz(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Running integral of f dg, trapezoid rule, starting at 0."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(g))])


def test_replay_reproduces_the_compiled_loop(nominal_case, nominal_run):
    traj, _ = nominal_run
    X = _replay_substeps(nominal_case, traj)[:: nominal_case.sim.substeps]
    np.testing.assert_array_equal(X[:, m.X_XP], traj["x_p"])
    np.testing.assert_array_equal(X[:, m.X_PB], traj["p_b"])


def test_carried_inflow_matches_the_volume_terms(nominal_case, nominal_run):
    """Not a flow balance: Q_b is the kernel's own inflow variable, the one its dp_b/dt uses,
    so this holds for any error in the valve or leakage flows (tests/test_oil_balance.py
    checks those); it checks V(x_p), the areas and beta_e. Eq (1) integrates to
    Q_b(t) = A_b (x_p(t) - x_p(0)) + (1/beta) int V_b(x_p) dp_b, where
    Q_b is the accumulated net inflow (valve, internal and external leakage) carried in the
    state; Eq (2) to Q_t(t) = -A_t (x_p(t) - x_p(0)) + (1/beta) int V_t(x_p) dp_t. The
    integrals are taken along the substep trajectory; the residual is checked at every
    substep of the nominal pulse (0.6 mm of travel, 3 MPa of pressure change)."""
    a = nominal_case.rig.actuator
    X = _replay_substeps(nominal_case, nominal_run[0])
    xp, dx = X[:, m.X_XP], X[:, m.X_XP] - X[0, m.X_XP]
    for Q, area, V, pk in (
        (X[:, m.X_QB], a.A_b, a.V_b + a.A_b * xp, m.X_PB),
        (X[:, m.X_QT], -a.A_t, a.V_t - a.A_t * xp, m.X_PT),
    ):
        predicted = area * dx + _cumtrapz(V, X[:, pk]) / a.beta_e
        scale = np.max(np.abs(Q))
        assert scale > 2.5e-7  # the run moved oil: A_b x 0.6 mm is 2.9e-7 m^3
        assert np.max(np.abs(Q - predicted)) < BALANCE_TOL * scale
        # a balance that forgets the moving boundary in V(x_p) misses by ~1e-3: detectable
        frozen = area * dx + V[0] * (X[:, pk] - X[0, pk]) / a.beta_e
        assert np.max(np.abs(Q - frozen)) > 100 * BALANCE_TOL * scale


# --- steady state: zero error when matched, the leakage offset Delta/k_o when not ------------


def _ideal_nominal(nominal_case: Case, model) -> Case:
    ctl = dataclasses.replace(nominal_case.controller, model=model)
    return dataclasses.replace(nominal_case, rig=ideal(), controller=ctl)


STEADY = ((0.4, 0.5), (0.9, 1.0))  # [s] windows long after each transition of the pulse


def test_matched_nlc_has_no_steady_state_error(nominal_case, matched_model):
    """Nominal k_o, Ts = 1 ms, 10 substeps, ideal rig, controller model = truth: at rest the
    ZOH is exact and f_F, g_F cancel exactly, so e -> 0. Bound: 1e-4 of the 3 kN step."""
    traj = simulate(_ideal_nominal(nominal_case, matched_model(ideal())))
    assert traj.ok
    t, e = traj["t"], traj["F"] - traj["F_d"]
    for lo, hi in STEADY:
        assert np.max(np.abs(e[(t >= lo) & (t <= hi)])) < 0.3


@pytest.mark.parametrize("C_L_model", [0.0, 1e-12])
def test_leakage_mismatch_offset_is_delta_over_ko(nominal_case, matched_model, C_L_model):
    """A wrong C_L in the controller leaves Delta = f_F - f_F_hat uncompensated, so at rest
    de/dt = -k_o e + Delta gives e = Delta / k_o with Delta = beta (C_L - C_L_hat)
    (p_t - p_b)(A_b/V_b(x) + A_t/V_t(x)) from Eq (16), evaluated on the rig's state."""
    rig = ideal()
    model = dataclasses.replace(matched_model(rig), C_L=C_L_model)
    case = _ideal_nominal(nominal_case, model)
    traj = simulate(case)
    a, k = rig.actuator, int(np.searchsorted(traj["t"], 0.5))
    xp, pb, pt = traj["x_p"][k], traj["p_b"][k], traj["p_t"][k]
    cap = a.A_b / (a.V_b + a.A_b * xp) + a.A_t / (a.V_t - a.A_t * xp)
    predicted = a.beta_e * (a.C_L - C_L_model) * (pt - pb) * cap / case.controller.k_o
    assert abs(predicted) > 50.0  # an offset worth measuring (about 100 N)
    assert traj["F"][k] - traj["F_d"][k] == pytest.approx(predicted, rel=5e-3)


# --- stop conditions: recorded with the status, never raised ---------------------------------


def test_unstable_gain_is_recorded_not_raised(nominal_case):
    """k_o Ts = 20 (the discrete error loop is unstable above 2) with a fast 160 Hz spool that
    does not filter the bang-bang current: the pressures leave [0, 1.5 p_S], the run stops."""
    rig = nominal_case.rig
    rig = dataclasses.replace(rig, valve=dataclasses.replace(rig.valve, f_n=160.0))
    case = dataclasses.replace(
        nominal_case, rig=rig, controller=dataclasses.replace(nominal_case.controller, k_o=20000.0)
    )
    traj, metrics = evaluate(case)
    assert traj.status.startswith("unstable: ")
    assert traj.status in STATUS.values()
    assert 2 <= traj.data.shape[0] < traj.n_planned
    assert np.all(np.isfinite(traj.data))  # stopped before the state went non-finite
    assert set(metrics) and all(isinstance(v, float) for v in metrics.values())


def test_falling_piston_stops_at_the_end_stop(nominal_case):
    """No specimen spring (K_s = 0): nothing holds the piston against gravity and the 3 kN
    pulse, so it runs into an end stop of the 102 mm stroke."""
    rig = nominal_case.rig
    rig = dataclasses.replace(rig, specimen=dataclasses.replace(rig.specimen, K_s=0.0))
    traj = simulate(dataclasses.replace(nominal_case, rig=rig))
    assert traj.status == "unstable: piston at an end stop"
    assert traj.data.shape[0] < traj.n_planned
    assert abs(traj["x_p"][-1]) >= rig.actuator.stroke / 2
    assert np.all(np.abs(traj["x_p"][:-1]) < rig.actuator.stroke / 2)


def test_specimen_hysteresis_state_stays_in_its_bounds(nominal_case):
    """With the Dahl element on, z = (F_L - K_s (x_p - x_s0) - c_s v_p) / F_hyst recovered
    from the recorded channels saturates near +-1 through the pulse and never passes 1."""
    rig = nominal_case.rig
    spec = dataclasses.replace(
        rig.specimen, F_hyst=100.0, eta=0.0, x_hyst=5e-5
    )  # 0.29 mm travel: ~6 x_hyst
    traj = simulate(dataclasses.replace(nominal_case, rig=dataclasses.replace(rig, specimen=spec)))
    assert traj.ok
    z = (traj["F_L"] - spec.K_s * (traj["x_p"] - spec.x_s0) - spec.c_s * traj["v_p"]) / 100.0
    assert np.max(np.abs(z)) <= 1.0 + 1e-9
    assert np.max(z) > 0.99 and np.min(z) < -0.99


def test_case_content_equals_dataclasses_asdict():
    """Case.to_dict (and so every run id) is what dataclasses.asdict gives, for every case of
    the robustness study (tuples, nested dataclasses, every controller kind)."""
    from ehbench.study.groups import expand
    from ehbench.study.spec import load_spec

    spec = load_spec(Path(__file__).resolve().parents[1] / "experiments" / "robustness.yaml")
    cases = [sc.case for sc in expand(spec)]
    assert {c.controller_kind for c in cases} >= {"nlc", "pid", "lsfi"}
    for c in cases:
        d = c.to_dict()
        assert d["rig"] == dataclasses.asdict(c.rig)
        assert d["controller"] == {"kind": c.controller_kind, **dataclasses.asdict(c.controller)}
        assert d["reference"] == {"kind": c.reference_kind, **dataclasses.asdict(c.reference)}
        assert d["sim"] == dataclasses.asdict(c.sim)
