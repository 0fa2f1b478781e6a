"""The NLC's sign rule (controller.sign_rule): 'previous' (Eq 22 with the previous sample's
sign, the paper's) against 'exact' (sgn(i) = sgn(v - f_F), which solves Eq (22) exactly since
g_F > 0 on both branches)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ehbench.control import nlc
from ehbench.control.model import PlantModel
from ehbench.rig.signals import N_SIGNALS, Y_DFD, Y_FD, Y_PB, Y_PT, Y_V, Y_X
from ehbench.sim.evaluate import evaluate


def _y(pb: float, pt: float, fd: float, dfd: float = 0.0, v: float = 0.0) -> np.ndarray:
    y = np.zeros(N_SIGNALS)
    y[Y_PB], y[Y_PT], y[Y_FD], y[Y_DFD], y[Y_V], y[Y_X] = pb, pt, fd, dfd, v, 0.0
    return y


def _residual(cp: np.ndarray, y: np.ndarray, i: float) -> float:
    """g_F(sgn i) i + f_F - v of Eq (22) [N/s] (0: the current solves it)."""
    e = cp[nlc.M_AB] * y[Y_PB] - cp[nlc.M_AT] * y[Y_PT] - y[Y_FD]
    v_cmd = cp[nlc.C_FF] * y[Y_DFD] - cp[nlc.C_KO] * e
    g = nlc.g_F(cp, y[Y_X], y[Y_PB], y[Y_PT], 1.0 if i >= 0 else -1.0)
    return g * i + nlc.f_F(cp, y[Y_X], y[Y_V], y[Y_PB], y[Y_PT]) - v_cmd


@pytest.mark.parametrize("force_error", [-200.0, 200.0])
def test_exact_rule_solves_eq22_and_previous_does_not_after_a_sign_change(force_error):
    model = PlantModel()
    pb = 12e6
    pt = pb - (1000.0 + force_error) / model.A_b  # F_p = 1000 N + error, F_d = 1000 N
    y = _y(pb, pt, 1000.0)
    wrong_prev = 1.0 if force_error > 0 else -1.0  # the sign the new current does not have
    for rule, solves in (("exact", True), ("previous", False)):
        cp = nlc.pack(nlc.NLCParams(model=model, sign_rule=rule))
        cs = np.array([wrong_prev])
        i = nlc.step(cp, cs, y)
        assert np.sign(i) == -np.sign(force_error)
        r = abs(_residual(cp, y, i)) / (cp[nlc.C_KO] * abs(force_error))
        assert (r < 1e-12) if solves else (r > 1e-3), (rule, r)


def test_unknown_sign_rule_is_rejected():
    with pytest.raises(ValueError, match="sign_rule"):
        nlc.NLCParams(sign_rule="next")


def _run(case, rule: str, k_o: float, **friction):
    ctl = dataclasses.replace(case.controller, sign_rule=rule, k_o=k_o)
    rig = dataclasses.replace(case.rig, friction=dataclasses.replace(case.rig.friction, **friction))
    traj, _ = evaluate(dataclasses.replace(case, controller=ctl, rig=rig))
    assert traj.ok
    return traj


# nominal tracking (preset, k_o = 750): max |F_previous - F_exact| observed 0.63 N of the
# 3 kN step, peak currents equal; the rules differ only at the samples where i changes sign
AGREE_TOL = 3.0  # [N]


def test_both_rules_agree_in_smooth_tracking(nominal_case):
    a, b = _run(nominal_case, "previous", 750.0), _run(nominal_case, "exact", 750.0)
    assert float(np.max(np.abs(a["F"] - b["F"]))) <= AGREE_TOL
    assert float(np.max(np.abs(a["i"]))) == pytest.approx(float(np.max(np.abs(b["i"]))), rel=1e-3)


def test_exact_rule_gives_a_smaller_current_in_a_limit_cycle(nominal_case):
    """No seal friction (F_c = F_s = 0) and k_o = 1500: with the previous sign the loop
    runs a full-current limit cycle (peak 50 mA, rms 24.0 mA over the hold 0.3-0.6 s); the
    exact rule 16.9 mA peak, rms 9.3 mA."""
    a = _run(nominal_case, "previous", 1500.0, F_c=0.0, F_s=0.0)
    b = _run(nominal_case, "exact", 1500.0, F_c=0.0, F_s=0.0)
    hold = (a["t"] > 0.3) & (a["t"] < 0.6)
    rms_a, rms_b = (float(np.sqrt(np.mean(t["i"][hold] ** 2))) for t in (a, b))
    assert rms_a > 0.01  # the previous-sign loop is in its limit cycle (> 10 mA rms)
    assert rms_b < 0.6 * rms_a
