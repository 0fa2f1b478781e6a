"""The frequency_response study kind, the bandwidth derivation and the cross-check of the
measured small-amplitude response against python-control's frequency response of the
quasi-linear closed loop (ehbench.analysis.linear_loop)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ehbench.analysis.frequency import TOL_DB, TOL_DEG, crossing, curve_summary
from ehbench.analysis.linear_loop import (
    _zoh,
    closed_loop_response,
    flow_gain_factor,
    friction_damping,
    hysteresis_describing,
    lugre_describing,
    mechanics_describing,
    plant_ss,
)
from ehbench.cli import app
from ehbench.sim.cycles import Block, settled_response
from ehbench.sim.simulate import simulate
from ehbench.study.frequency import frequency_count
from ehbench.study.groups import expand, raw_count
from ehbench.study.spec import load_spec

control = pytest.importorskip("control")

SPEC = """name: fr
rig: {preset: paper}
controller: {kind: pid}
reference: {kind: sine, offset: 4 kN, amplitude: 200 N, frequency: 10 Hz}
sim: {Ts: 1 ms, duration: 0.5 s}
groups:
  response:
    kind: frequency_response
    controllers: [pid]
    frequencies: [4.6416 Hz, 10 Hz, 21.544 Hz]
    amplitudes: [200 N]
    mean: 4 kN
    cycles: 3
"""


def _spec(tmp_path: Path, text: str = SPEC) -> Path:
    p = tmp_path / "fr.yaml"
    p.write_text(text)
    return p


def test_expansion_counts_durations_and_sine_cases(tmp_path):
    text = SPEC.replace("controllers: [pid]", "controllers: [pid, lsfi]").replace(
        "cycles: 3", "cycles: 3\n    mismatch: {controller.model.beta_e: [0.5, 2]}"
    )
    spec = load_spec(_spec(tmp_path, text))
    cases = expand(spec)
    body = spec.doc["groups"]["response"]
    assert len(cases) == raw_count(body) == frequency_count(body) == 2 * 3 * 1 * 3
    c = cases[0].case
    assert c.reference_kind == "sine" and c.reference.offset == 4000.0
    assert c.reference.amplitude == 200.0 and c.reference.frequency == pytest.approx(4.6416)
    # settling window max(0.1 s, 1 cycle) + 3 cycles, whole samples
    assert c.sim.duration == pytest.approx(math.ceil((1 + 3) / 4.6416 / 1e-3) * 1e-3)
    betas = sorted({sc.case.controller.model.beta_e for sc in cases})
    assert betas == pytest.approx([425e6, 850e6, 1700e6])
    assert cases[3].case.controller.model.beta_e == pytest.approx(425e6)  # after the nominal


def test_crossings_of_a_first_order_curve():
    """A first-order lag 1/(1 + j f/fc): 45 deg at fc, -3 dB at fc sqrt(10^0.3 - 1); the
    log-linear interpolation over 40 points a decade recovers both within 0.2 %."""
    fc = 17.0
    f = np.geomspace(1.0, 100.0, 81)
    H = 1.0 / (1.0 + 1j * f / fc)
    s = curve_summary(f, 20 * np.log10(np.abs(H)), -np.degrees(np.angle(H)))
    assert s["f45_hz"] == pytest.approx(fc, rel=2e-3)
    assert s["bandwidth_hz"] == pytest.approx(fc * math.sqrt(10**0.3 - 1), rel=2e-3)
    assert math.isnan(s["f90_hz"])  # never reached: NaN
    assert math.isnan(crossing(f, np.zeros(f.size), -3.0, falling=True))


def test_zoh_matches_python_control():
    A = np.array([[0.0, 1.0], [-400.0, -8.0]])
    B = np.array([[0.0], [400.0]])
    Ad, Bd = _zoh(A, B, 1e-3)
    ref = control.sample_system(control.ss(A, B, np.eye(2), np.zeros((2, 1))), 1e-3, "zoh")
    np.testing.assert_allclose(Ad, ref.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Bd, ref.B, rtol=1e-12, atol=1e-14)


def test_describing_functions_limits():
    f = flow_gain_factor(4.0, 16.0, 0.0, 1.0)  # a sine about 0: the mean slope (2 + 4)/2 / 2
    assert f == pytest.approx(1.5, rel=1e-3)
    assert flow_gain_factor(4.0, 16.0, 1.0, 0.5) == pytest.approx(1.0)  # never crosses zero


def test_describing_functions_tanh_friction():
    """friction.model tanh (set explicitly): at slow speeds the slope of g(0) tanh(v/v_eps),
    F_s / v_eps (F_c / v_eps without a Stribeck bump); far beyond v_eps Coulomb's
    4 F_c / (pi V)."""
    from ehbench.rig.presets import PRESETS

    base = PRESETS["paper"]()
    rig = dataclasses.replace(base, friction=dataclasses.replace(base.friction, model="tanh"))
    fr = rig.friction
    assert friction_damping(rig, 1e-6) == pytest.approx(fr.F_s / fr.v_eps, rel=1e-3)
    flat = dataclasses.replace(rig, friction=dataclasses.replace(fr, F_s=fr.F_c))
    assert friction_damping(flat, 1e-6) == pytest.approx(fr.F_c / fr.v_eps, rel=1e-3)
    V = 1.0
    assert friction_damping(rig, V) == pytest.approx(4 * fr.F_c / (math.pi * V), rel=1e-2)
    w = 2 * math.pi * 10.0  # the mechanics DF of the tanh branch is that damping, no stiffness
    k, c = mechanics_describing(flat, 1e-3 / w, w)
    kh, ch = hysteresis_describing(flat.specimen, 1e-3 / w, w)
    assert k - kh == 0.0 and c - ch == pytest.approx(friction_damping(flat, 1e-3), rel=1e-12)


def test_describing_functions_lugre_and_dahl():
    """The LuGre cycle against closed forms: presliding (X -> 0) is the linearisation
    z' = v, a spring sigma0 and a damper sigma1; far beyond the presliding range it is
    Coulomb's 4 F_c / (pi X w); without sigma1 and Stribeck bump it is a Dahl element
    (F_c, x_h = F_c / sigma0), whose closed-form loop it must reproduce. The pad's Dahl:
    F_hyst / x_hyst at small amplitude and the loop area of dahl_loop_area. Negative
    control: the tanh branch's slope differs from the LuGre linearisation by orders."""
    from ehbench.rig.params import dahl_loop_area
    from ehbench.rig.presets import PRESETS

    rig = PRESETS["paper"]()
    fr, sp = rig.friction, rig.specimen
    assert fr.model == "lugre"
    w = 2 * math.pi * 10.0
    k, c = lugre_describing(rig, 1e-9, w)
    assert k == pytest.approx(fr.sigma0, rel=1e-3)
    assert c == pytest.approx(fr.sigma1, rel=1e-3)
    X = 0.05  # 1700 times the presliding range, 3 m/s: sliding
    k, c = lugre_describing(rig, X, w)
    assert c == pytest.approx(4 * fr.F_c / (math.pi * X * w), rel=1e-2)
    dahl_like = dataclasses.replace(rig, friction=dataclasses.replace(fr, sigma1=0.0, F_s=fr.F_c))
    # the in-phase part left by the reversals over the presliding travel (4 % of F_c here)
    assert abs(lugre_describing(dahl_like, X, w)[0]) * X < 0.1 * fr.F_c
    twin = dataclasses.replace(sp, eta=0.0, F_hyst=fr.F_c, x_hyst=fr.F_c / fr.sigma0)
    for X in (1e-6, 2e-5, 1e-4):
        np.testing.assert_allclose(
            lugre_describing(dahl_like, X, w), hysteresis_describing(twin, X, w), rtol=1e-3
        )
    F_h = sp.F_hyst_eff
    kh, ch = hysteresis_describing(sp, 1e-9, w)
    assert kh == pytest.approx(F_h / sp.x_hyst, rel=1e-6)
    for X in (2e-5, 2e-4, 1e-3):
        kh, ch = hysteresis_describing(sp, X, w)
        assert math.pi * X * X * w * ch == pytest.approx(
            dahl_loop_area(F_h, sp.x_hyst, X), rel=1e-4
        )
    k, c = mechanics_describing(rig, 1e-9, w)  # LuGre + Dahl, small amplitude
    assert k == pytest.approx(fr.sigma0 + F_h / sp.x_hyst, rel=1e-3)
    tanh = dataclasses.replace(rig, friction=dataclasses.replace(fr, model="tanh"))
    assert mechanics_describing(tanh, 1e-9, w)[1] > 10 * c  # negative control


def _measured(case) -> tuple[float, float]:
    tr = simulate(case)
    r = case.reference
    res = settled_response(
        tr["t"], tr["F"], tr["F_d"], Block(0.0, r.frequency, r.offset, r.amplitude, None)
    )
    return 20 * math.log10(res["amplitude_ratio"]), res["phase_lag_deg"]


@pytest.mark.parametrize("friction", ["lugre", "tanh"])
def test_cross_check_pid_at_three_frequencies(tmp_path, friction):
    """The PID's measured 200 N response about 4 kN against python-control's response of the
    quasi-linear loop, at 4.6, 10 and 21.5 Hz (below its bandwidth): within TOL_DB = 0.5 dB
    and TOL_DEG = 5 deg, for either friction model of the rig (the loop's describing
    functions follow rig.friction.model). Negative control: the same loop with the PID's
    gains 30 % high (a wrong loop) misses the tolerance."""
    text = SPEC.replace("{preset: paper}", f"{{preset: paper, friction: {{model: {friction}}}}}")
    cases = [sc.case for sc in expand(load_spec(_spec(tmp_path, text)))]
    assert cases[0].rig.friction.model == friction
    f = np.array([c.reference.frequency for c in cases])
    mag, lag = closed_loop_response(cases[0], 4000.0, f, 200.0)
    meas = [_measured(c) for c in cases]
    for (m_db, m_deg), l_db, l_deg in zip(meas, mag, lag, strict=True):
        assert abs(m_db - l_db) <= TOL_DB
        assert abs(m_deg - l_deg) <= TOL_DEG
    ctl = cases[0].controller
    wrong = dataclasses.replace(
        cases[0], controller=dataclasses.replace(ctl, Kp=1.3 * ctl.Kp, Ki=1.3 * ctl.Ki)
    )
    wmag, wlag = closed_loop_response(wrong, 4000.0, f, 200.0)
    dev = [
        max(abs(m[0] - a) / TOL_DB, abs(m[1] - b) / TOL_DEG)
        for m, a, b in zip(meas, wmag, wlag, strict=True)
    ]
    assert max(dev) > 1.0


def test_plant_with_spool_has_six_states_and_unit_dc_gain_loop(tmp_path):
    case = expand(load_spec(_spec(tmp_path)))[0].case
    A, B, C = plant_ss(case, 4000.0)
    assert A.shape == (6, 6) and B.shape == (6, 1) and C.shape == (5, 6)
    mag, lag = closed_loop_response(case, 4000.0, np.array([0.01]))
    assert mag[0] == pytest.approx(0.0, abs=1e-3)  # integral action: unit gain at DC
    assert lag[0] == pytest.approx(0.0, abs=0.05)


def test_run_analyse_report_end_to_end(tmp_path, monkeypatch):
    """run stores /frequency_response; analyse prints the bandwidth table; the report draws
    the Bode and per-cycle figures and the bandwidth table."""
    text = SPEC + (
        "  blocks:\n    set:\n      reference: {kind: sine_blocks, offset: 4 kN, "
        "amplitudes: [1 kN, 2 kN], cycles: [3, 3], frequency: 10 Hz}\n      sim.duration: 0.6 s\n"
    )
    monkeypatch.chdir(tmp_path)
    spec = _spec(tmp_path, text)
    runner = CliRunner()
    res = runner.invoke(app, ["run", str(spec), "-o", "r.h5", "-j", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    from ehbench.store.frequency_io import read_frequency

    payload = read_frequency(tmp_path / "r.h5")
    assert payload is not None and len(payload["points"]) == 3
    assert payload["cross_checks"][0]["within"] is True
    (blocks,) = payload["cyclic"]
    assert len(blocks["cycles"]) == 6
    res = runner.invoke(app, ["analyse", "r.h5"])
    assert res.exit_code == 0, res.output
    assert "bandwidth" in res.output and "cross-check pid" in res.output
    res = runner.invoke(app, ["analyse", "r.h5", "--json"])
    assert res.exit_code == 0, res.output
    assert len(json.loads(res.output)["periodic"]["curves"]) == 1  # valid JSON (NaN as null)
    res = runner.invoke(app, ["report", "r.h5", "-o", "rep"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "rep" / "bode_response.png").is_file()
    assert (tmp_path / "rep" / "cycles_blocks.png").is_file()
    assert "-3 dB [Hz]" in (tmp_path / "rep" / "index.html").read_text()
