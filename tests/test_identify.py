"""Tests of the grey-box identification (ehbench.identify) and the position controller.

The acceptance of issue 7: with the rig's truth at Table A.1 and noise-free sensors every
estimate within 1 %; with the default sensor noise and the 30 Hz LVDT filter beta_e and
each Cv within 5 %, C_L within 20 % or 0.1 cm^3/(s MPa); other truths recovered. The rig's
own equations (the compiled rhs) are the independent reference for the regressors.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.control import CONTROLLERS
from ehbench.control.position import PositionChirp, PositionPIParams
from ehbench.core.strict import SpecError
from ehbench.identify import (
    experiment_cases,
    identify,
    load_identify_spec,
    plot_residuals,
    write_outputs,
)
from ehbench.identify.regressors import (
    interval_mean,
    lvdt_a,
    lvdt_filter,
    lvdt_inverse,
    prepare,
    record,
    regressions,
    spool_response,
)
from ehbench.reference import Chirp
from ehbench.sim.case import Case, SimSettings
from ehbench.sim.simulate import simulate
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "experiments" / "identify.yaml"
# noise-free: one run of each chirp is enough (repeats only average the noise)
NOISE_FREE = ["rig.sensors.p_noise=0 Pa", "rig.sensors.p_quant=0 Pa", "rig.sensors.x_noise=0 m",
              "rig.sensors.x_quant=0 m", "experiment.repeats=1"]  # fmt: skip
TABLE_A1 = ["rig.actuator.beta_e=850 MPa", "rig.actuator.C_L=0.5 cm^3/(s*MPa)"] + [
    f"rig.valve.Cv{j}={v} cm^3/(s*mA*MPa^0.5)"
    for j, v in zip((1, 2, 3, 4), (2.80, 2.73, 2.77, 2.70), strict=True)]  # fmt: skip
OTHER = ["rig.actuator.beta_e=1200 MPa", "rig.actuator.C_L=1.2 cm^3/(s*MPa)"] + [
    f"rig.valve.Cv{j}={v} cm^3/(s*mA*MPa^0.5)"
    for j, v in zip((1, 2, 3, 4), (3.10, 2.50, 2.90, 2.60), strict=True)]  # fmt: skip
PORTS = ("beta_b", "beta_t", "Cv1", "Cv2", "Cv3", "Cv4", "C_Lb", "C_Lt")
CL_ABS = 0.1e-12  # 0.1 cm^3/(s MPa) [m^3/(s Pa)]


@pytest.fixture(scope="module")
def run():
    """identify() of the default spec with overrides, cached per override list."""
    cache: dict[tuple[str, ...], object] = {}

    def _run(*overrides: str, printed_signs: bool = False):
        key = (*overrides, str(printed_signs))
        if key not in cache:
            cache[key] = identify(load_identify_spec(SPEC, list(overrides)), printed_signs)
        return cache[key]

    return _run


def _rel(result, name: str) -> float:
    r = result.row(name)
    return abs(r.value / r.truth - 1.0)


def _one_record(*overrides: str):
    spec = load_identify_spec(SPEC, [*NOISE_FREE, *overrides])
    case = experiment_cases(spec)[0]
    traj = simulate(case)
    return spec, case, traj


# --- the regressors against the rig's own equations ----------------------------------------


def test_spool_response_is_the_rigs_spool():
    """The exact ZOH spool of the regression reproduces the rig's RK4 spool state x_v at every
    sample of a closed-loop run (an independent integration of the same second-order lag)."""
    spec, case, traj = _one_record()
    v = spec.rig.valve
    start, end, mean = spool_response(traj["i"], case.sim.Ts, v.f_n, v.zeta)
    scale = np.max(np.abs(traj["x_v"]))
    assert np.max(np.abs(start - traj["x_v"][:-1])) < 1e-6 * scale
    assert np.max(np.abs(end - traj["x_v"][1:])) < 1e-6 * scale
    # interval means against an adaptive integration of the same lag with its integral
    w, z = 2 * np.pi * v.f_n, v.zeta
    state, ref = np.zeros(3), np.empty(300)
    for k in range(300):
        sol = solve_ivp(lambda _t, s, u=traj["i"][k]: [s[1], w * w * (u - s[0]) - 2 * z * w * s[1],
                        s[0]], (0.0, case.sim.Ts), state, rtol=1e-11, atol=1e-14)  # fmt: skip
        state = sol.y[:, -1].copy()
        ref[k], state[2] = state[2] / case.sim.Ts, 0.0
    assert np.max(np.abs(mean[:300] - ref)) < 1e-4 * scale


@pytest.mark.parametrize("printed, bound", [(False, 2e-4), (True, None)])
def test_rows_hold_with_the_true_parameters(printed, bound):
    """Phi theta_true = y on the rig's noise-free signals to 2e-4 of the flow (quadrature of
    the sampled signals), both chambers; the printed D signs of Eqs (44)-(45) do not hold
    (residual > 10 % of the flow)."""
    spec, case, traj = _one_record()
    a, v = spec.rig.actuator, spec.rig.valve
    rec = record(traj, case, spec.analysis)
    prep = prepare(rec, spec.known, spec.analysis, 0.0)
    xv = spool_response(rec.i, rec.Ts, v.f_n, v.zeta)
    truths = ([1 / a.beta_e, v.Cv1, v.Cv2, a.C_L], [1 / a.beta_e, v.Cv3, v.Cv4, a.C_L])
    for reg, theta in zip(regressions(prep, xv, spec.known, spec.analysis, printed), truths,
                          strict=True):  # fmt: skip
        rel = np.std(reg.y - reg.phi @ np.array(theta)) / np.std(reg.y)
        assert (rel < bound) if bound else (rel > 0.1), rel


def test_lvdt_filter_inverse_and_the_kernel():
    """lvdt_inverse undoes the kernel's 30 Hz filter: it recovers x_p from the noise-free x_m,
    and lvdt_filter maps it back."""
    spec, case, traj = _one_record()
    a = lvdt_a(spec.known, case.sim.Ts)
    raw = lvdt_inverse(traj["x_m"], a)
    assert np.max(np.abs(raw[1:] - traj["x_p"][1:])) < 1e-12
    again = lvdt_filter(raw[:, None], a)[:, 0]
    assert np.max(np.abs(again - traj["x_m"])) < 1e-12


def test_interval_mean_exact_for_cubics():
    t = np.arange(12.0)
    f = 0.3 * t**3 - 2 * t**2 + t - 5
    exact = np.diff(0.075 * t**4 - 2 * t**3 / 3 + t**2 / 2 - 5 * t)
    assert np.allclose(interval_mean(f)[1:-1], exact[1:-1], rtol=0, atol=1e-12)


# --- the acceptance --------------------------------------------------------------------------


def test_noise_free_table_a1_every_estimate_within_1pct(run):
    result = run(*NOISE_FREE, *TABLE_A1)
    for name in (*PORTS, "beta_e", "Cv", "C_L"):
        assert _rel(result, name) < 0.01, (name, result.row(name))


def test_default_noise_within_the_tolerances(run):
    result = run(*TABLE_A1)
    assert _rel(result, "beta_e") < 0.05, result.row("beta_e")
    for name in ("Cv", "Cv1", "Cv2", "Cv3", "Cv4"):
        assert _rel(result, name) < 0.05, (name, result.row(name))
    cl = result.row("C_L")
    assert abs(cl.value - cl.truth) < max(0.2 * cl.truth, CL_ABS), cl


def test_other_truth_recovered_noise_free(run):
    result = run(*NOISE_FREE, *OTHER)
    for name in (*PORTS, "beta_e", "Cv", "C_L"):
        assert _rel(result, name) < 0.01, (name, result.row(name))
    assert result.row("beta_e").value > 1100e6  # not the Table A.1 value


def test_other_truth_recovered_with_noise(run):
    result = run(*OTHER, "rig.valve.f_n=140 Hz", "rig.valve.zeta=0.75")
    assert _rel(result, "beta_e") < 0.05, result.row("beta_e")
    for name in ("Cv1", "Cv2", "Cv3", "Cv4"):
        assert _rel(result, name) < 0.05, (name, result.row(name))
    assert _rel(result, "C_L") < 0.2
    assert _rel(result, "spool_f_n") < 0.02, result.row("spool_f_n")


def test_zero_leakage_within_the_absolute_tolerance(run):
    result = run(*NOISE_FREE, "rig.actuator.C_L=0 cm^3/(s*MPa)", "rig.actuator.beta_e=600 MPa")
    assert abs(result.row("C_L").value) < 0.01 * CL_ABS
    assert _rel(result, "beta_e") < 0.01


def test_printed_signs_of_eqs_44_45_fail(run):
    """Taken literally (+D2, +D4) the fit cannot recover the return-port coefficients."""
    result = run(*NOISE_FREE, *TABLE_A1, "analysis.spool=datasheet", "known.spool_f_n=100 Hz",
                 "known.spool_zeta=0.6", printed_signs=True)  # fmt: skip
    worst = max(_rel(result, n) for n in ("Cv2", "Cv4", "beta_e"))
    assert worst > 0.2


def test_neglecting_the_spool_biases_beta(run):
    """The paper's x_v = i on a rig with a 100 Hz spool: beta_e far outside 5 %, even
    noise-free (the fit is ill-conditioned in the beta-Cv direction)."""
    result = run(*NOISE_FREE, *TABLE_A1, "analysis.spool=none")
    assert _rel(result, "beta_e") > 0.2


def test_standard_errors_match_the_errors_at_default_noise(run):
    """The standard errors are of the size of the actual errors: within 3 se of the truth
    (over 6 seeds the 95 % intervals held the truth 94 % of the time, bench_identify), and
    informative (beta_e to better than 3 %, Cv and C_L to better than 1 %)."""
    result = run(*TABLE_A1)
    for name, rel in (("beta_e", 0.03), ("Cv", 0.01), ("C_L", 0.01)):
        r = result.row(name)
        assert abs(r.value - r.truth) <= 3.0 * r.se, r
        assert r.se < rel * abs(r.value), r


# --- outputs, the model file, the CLI --------------------------------------------------------


def test_outputs_and_model_file_roundtrip(run, tmp_path, monkeypatch):
    result = run(*TABLE_A1)
    paths = write_outputs(result, tmp_path / "id.yaml")
    assert set(paths) == {"model", "md", "json", "npz"} and all(p.exists() for p in paths.values())
    doc = yaml.safe_load(paths["model"].read_text())
    assert set(doc) == {"beta_e", "Cv", "C_L"}
    table = json.loads(paths["json"].read_text())["estimates"]
    assert {r["name"] for r in table} >= {"beta_e", "Cv1", "C_L", "spool_f_n"}
    npz = np.load(paths["npz"])
    assert f"{result.fits[0].label}.bottom.residual" in npz.files
    spec = tmp_path / "nlc.yaml"
    base = yaml.safe_load((ROOT / "experiments" / "nominal.yaml").read_text())
    base["controller"]["model"] = {"from_file": str(paths["model"]), "p_R": "0.3 MPa"}
    spec.write_text(yaml.safe_dump(base))
    model = load_spec(spec).base.controller.model
    assert math.isclose(model.beta_e, result.row("beta_e").value, rel_tol=1e-4)
    assert math.isclose(model.Cv, result.row("Cv").value, rel_tol=1e-4)
    assert math.isclose(model.C_L, result.row("C_L").value, rel_tol=1e-4)
    png = plot_residuals(result, tmp_path / "res.png")
    assert png.stat().st_size > 1000


def test_model_file_errors_name_the_key(tmp_path):
    base = yaml.safe_load((ROOT / "experiments" / "nominal.yaml").read_text())
    bad = tmp_path / "bad.yaml"
    bad.write_text("beta_e: 800 MPa\nCv5: 1\n")
    for src, needle in ((str(tmp_path / "missing.yaml"), "is not a file"),
                        (str(bad), "'Cv5' is not a controller model field")):  # fmt: skip
        base["controller"]["model"] = {"from_file": src}
        spec = tmp_path / "s.yaml"
        spec.write_text(yaml.safe_dump(base))
        with pytest.raises(SpecError, match="controller.model.from_file") as info:
            load_spec(spec)
        assert needle in str(info.value)


def test_cli_identify_writes_files(tmp_path):
    out = tmp_path / "m.yaml"
    res = CliRunner().invoke(app, ["identify", str(SPEC), "-o", str(out), "--set",
                                   "experiment.repeats=1", "--set", "analysis.spool=datasheet",
                                   "--set", "known.spool_f_n=100 Hz", "--set",
                                   "known.spool_zeta=0.6"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "beta_e" in res.output and out.exists() and (tmp_path / "m.md").exists()


@pytest.mark.parametrize("override, path", [
    ("chirps[0]=1", "chirps"),
    ("analysis.spool=magic", "analysis.spool"),
    ("experiment.repetes=2", "experiment.repetes"),
    ("sim.duration=3 s", "sim.duration"),
    ("bogus=1", "bogus"),
])  # fmt: skip
def test_spec_errors_name_the_key_path(override, path, tmp_path):
    doc = yaml.safe_load(SPEC.read_text())
    if override.startswith("chirps[0]"):
        doc["chirps"][1]["f9"] = "1 Hz"
        path = "chirps[1].f9"
        override = None
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump(doc))
    with pytest.raises(SpecError) as info:
        load_identify_spec(spec, [override] if override else [])
    assert str(info.value).startswith(path), str(info.value)
    res = CliRunner().invoke(app, ["identify", str(spec)] + (["--set", override] if override
                                                            else []))  # fmt: skip
    assert res.exit_code == 2 and path in res.output


# --- the position controller ------------------------------------------------------------------


def test_position_pi_registered_and_tracks_a_slow_sine():
    entry = CONTROLLERS["position_pi"]
    assert entry.params_cls is PositionPIParams
    ref = PositionChirp(0.5e-3, 1e-3, 1.0, 1.0, 0.3, 2.0)
    x_d, dx_d = ref.evaluate(np.array([0.3, 0.55]))
    c_x, c_dx = Chirp(0.5e-3, 1e-3, 1.0, 1.0, 0.3, 2.0).evaluate(np.array([0.3, 0.55]))
    assert np.array_equal(x_d, c_x) and np.array_equal(dx_d, c_dx)
    spec = load_identify_spec(SPEC, NOISE_FREE)
    case = Case(spec.rig, "position_pi", spec.controller, "position_chirp", ref,
                SimSettings(duration=2.3, seed=1))  # fmt: skip
    traj = simulate(case)
    assert traj.ok
    late = traj["t"] > 0.8
    err = traj["x_p"][late] - traj["F_d"][late]
    # the leakage (C_L p_L ~ 5 cm^3/s at 1 mm on 5 MN/m) is not fed forward: ~15 % lag at 1 Hz
    assert np.std(err) < 0.2e-3
    assert 0.75e-3 < np.ptp(traj["x_p"][late]) / 2 < 1.1e-3
    assert np.max(np.abs(traj["i"])) <= spec.controller.i_max


def test_position_pi_integrator_removes_an_offset():
    """A constant position reference: the integral term drives the error to ~0 although the
    leakage and gravity need a standing current."""
    spec = load_identify_spec(SPEC, NOISE_FREE)
    ref = PositionChirp(0.8e-3, 1e-9, 1.0, 1.0, 5.0, 1.0)  # holds the offset until 5 s
    ctl = dataclasses.replace(spec.controller, kff=0.0)
    traj = simulate(Case(spec.rig, "position_pi", ctl, "position_chirp", ref,
                         SimSettings(duration=3.0, seed=1)))  # fmt: skip
    assert abs(traj["x_m"][-1] - 0.8e-3) < 2e-6
