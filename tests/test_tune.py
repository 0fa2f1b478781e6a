"""Tests of ehbench.tune (PID and LSFI tuning) and the ``ehbench tune`` command.

The full PID tune on experiments/comparison.yaml runs once (module fixture, ~5-10 s); the
determinism check runs a reduced search twice. Every criterion of a result is re-checked by
ordinary simulations through ``ehbench.sim.evaluate``, not by the tuner's own bookkeeping.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from ehbench.cli import app
from ehbench.control.lsfi import LSFIParams
from ehbench.control.pid import PIDParams
from ehbench.core.strict import SpecError, merge
from ehbench.sim.evaluate import evaluate
from ehbench.study.spec import load_spec
from ehbench.tune import (
    RULES,
    Criteria,
    Evaluation,
    IPDModel,
    TuneSettings,
    check_case,
    fit_ipd,
    itae,
    parallel,
    result_dict,
    result_yaml,
    scaled,
    simc_pi,
    tune_lsfi,
    tune_pid,
    tune_rule,
    tyreus_luyben,
)
from ehbench.tune import evaluate as tune_evaluate

ROOT = Path(__file__).resolve().parents[1]
COMPARISON = ROOT / "experiments" / "comparison.yaml"
#: A reduced PID search (two shapes, a few Nelder-Mead steps) for the determinism check.
QUICK = TuneSettings(log_ti_grid=(-2.5, -2.0, 0.5), log_td_grid=(-3.0, -3.0, 0.5), maxfev=6)


@pytest.fixture(scope="module")
def case():
    return load_spec(COMPARISON).base


@pytest.fixture(scope="module")
def tuned(case):
    return tune_pid(case)


@pytest.fixture(scope="module")
def simc(case):
    return tune_rule(case, "simc")


@pytest.fixture(scope="module")
def tyreus(case):
    return tune_rule(case, "tyreus-luyben")


def _make_tuning():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "make_tuning", ROOT / "experiments" / "make_tuning.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def tuned_lsfi(case):
    return tune_lsfi(case)


def _with(case, params):
    kind = "pid" if isinstance(params, PIDParams) else "lsfi"
    return dataclasses.replace(case, controller_kind=kind, controller=params)


def _passes(case, params, c: Criteria) -> bool:
    """Stable and at most max_oscillations sign changes after the peak, both events, by
    the ordinary evaluate() path."""
    traj, m = evaluate(_with(case, params))
    return traj.status == "ok" and max(m["oscillation_count"], m["oscillation_count_down"]) \
        <= c.max_oscillations  # fmt: skip


def _delayed(case):
    return dataclasses.replace(case, sim=dataclasses.replace(case.sim, delay=1))


# --- determinism ---------------------------------------------------------------------------


def test_pid_tuning_is_deterministic(case):
    a, b = tune_pid(case, QUICK), tune_pid(case, QUICK)
    assert (a.params.Kp, a.params.Ki, a.params.Kd) == (b.params.Kp, b.params.Ki, b.params.Kd)
    assert a.evaluation == b.evaluation
    assert a.n_simulations == b.n_simulations
    assert result_dict(a) == result_dict(b)


def test_lsfi_tuning_is_deterministic(case, tuned_lsfi):
    again = tune_lsfi(case)
    assert again.params == tuned_lsfi.params
    assert again.scan == tuned_lsfi.scan


# --- the results meet their own criteria, checked by independent runs -------------------------


@pytest.mark.parametrize("which", ["pid", "lsfi"])
def test_tuned_controller_meets_every_criterion_by_independent_runs(case, tuned, tuned_lsfi,
                                                                    which):  # fmt: skip
    r = tuned if which == "pid" else tuned_lsfi
    c = r.settings.criteria
    assert r.feasible
    traj, m = evaluate(_with(case, r.params))
    assert traj.status == "ok"
    for suffix, ev in zip(("", "_down"), traj.events, strict=True):
        step = abs(ev.F_to - ev.F_from)
        assert abs(m["steady_state_error_N" + suffix]) <= c.ss_tol * step
        assert m["oscillation_count" + suffix] <= c.max_oscillations
    assert itae(traj) == pytest.approx(r.evaluation.itae, rel=1e-12)
    # gain margin 2: every feedback gain doubled, still stable and not oscillating
    assert _passes(case, scaled(r.params, c.gain_margin), c)
    # delay margin: one more sample of computation delay at the nominal gains
    assert _passes(_delayed(case), r.params, c)


def test_pid_gain_is_the_largest_of_its_shape_meeting_the_margins(case, tuned):
    """1 % more gain (the bisection resolves 0.55 %) breaks one of the two margins."""
    c = tuned.settings.criteria
    hotter = scaled(tuned.params, 1.01)
    assert not (_passes(case, scaled(hotter, c.gain_margin), c)
                and _passes(_delayed(case), hotter, c))  # fmt: skip


def test_lsfi_poles_are_the_fastest_meeting_the_criteria(case, tuned_lsfi):
    """1 % faster dominant pair (the bisection resolves 0.3 %) fails a criterion."""
    p = tuned_lsfi.params
    faster = dataclasses.replace(p, wn=(1.01 * p.wn[0], p.wn[1]))
    c = tuned_lsfi.settings.criteria
    assert not tune_evaluate(case, faster, c).feasible(c)
    assert tune_evaluate(case, p, c).feasible(c)
    assert not tuned_lsfi.capped


def test_lsfi_family_keeps_the_hydraulic_pair_at_its_open_loop_eigenvalues(case, tuned_lsfi):
    from ehbench.control import DesignContext
    from ehbench.control.lsfi import design_model

    lm = design_model(tuned_lsfi.params.model, DesignContext(case.reference, case.sim.Ts))
    wn, zeta = tuned_lsfi.params.wn[1], tuned_lsfi.params.zeta[1]
    lam = complex(-zeta * wn, wn * math.sqrt(1 - zeta * zeta))
    assert np.min(np.abs(np.linalg.eigvals(lm.A[:4, :4]) - lam)) <= 1e-9 * wn
    assert tuned_lsfi.params.zeta[0] == tuned_lsfi.settings.zeta_c


def test_tuned_pid_gain_is_what_limits_the_objective(tuned):
    """Lower gains of the same shape track worse: the margins are the binding constraint."""
    values = [v for _, v in sorted(tuned.ray)]
    assert values[0] > values[1] > values[2] > tuned.evaluation.itae


def test_the_margins_reject_a_hotter_pid(case, tuned):
    """The criteria can fail: 1.5x the tuned gains has a gain margin below 2."""
    c = tuned.settings.criteria
    ev = tune_evaluate(case, scaled(tuned.params, 1.5), c)
    assert ev.margin < c.gain_margin
    assert not ev.feasible(c)


def test_the_search_moves_beyond_the_best_grid_shape(case, tuned):
    """Nelder-Mead's result is never worse than its start vertex by construction; checked
    here is that the search did something: the tuned PID's ITAE and the grid best's, each
    recomputed by an ordinary run, differ by more than 1 % (observed 3.7 %: 0.618 against
    0.642) in favour of the tuned one."""
    from ehbench.tune.pid import base_pid, gain_unit, pid_of

    g, s = tuned.grid_best, tuned.settings
    base = base_pid(case)
    kp0 = gain_unit(base.model, case.reference, s.k_ref)
    grid_itae = itae(evaluate(_with(case, pid_of(base, g.gain * kp0, g.log_ti, g.log_td)))[0])
    assert grid_itae == pytest.approx(g.evaluation.itae, rel=1e-12)
    assert itae(evaluate(_with(case, tuned.params))[0]) < 0.99 * grid_itae
    assert tuned.converged


STALE = (
    "stale: the rig preset or the tuning changed; run `make tune` "
    "(experiments/make_tuning.py) and commit what it rewrites"
)


def test_pid_defaults_are_the_simc_gains_of_the_comparison_spec(simc):
    """docs/controllers.md and experiments/comparison.yaml say the PIDParams defaults are the
    SIMC PI of `ehbench tune experiments/comparison.yaml --controller pid --rule simc`."""
    d = PIDParams()
    for name in ("Kp", "Ki", "Kd", "tau_d"):
        fresh = getattr(simc.params, name)
        assert getattr(d, name) == pytest.approx(fresh, rel=1e-9, abs=1e-300), (
            f"PIDParams.{name} = {getattr(d, name)!r}, a fresh SIMC tune gives {fresh!r}: {STALE}"
        )


def test_pid_rules_groups_are_the_fresh_gains_of_every_rule(simc, tyreus, tuned):
    """The generated block of experiments/robustness.yaml holds each rule's fresh gains."""
    mt = _make_tuning()
    gains = {r.rule if hasattr(r, "rule") else "min-itae": (r.params.Kp, r.params.Ki, r.params.Kd)
             for r in (simc, tyreus, tuned)}  # fmt: skip
    block = mt.rule_groups({rule: gains[rule] for rule in RULES})
    assert block in (ROOT / "experiments" / "robustness.yaml").read_text(), STALE


def test_make_tuning_rewrites_only_what_it_owns():
    """Writing the current gains back changes neither file (the rewrite is mechanical and
    idempotent); other gains change exactly the three defaults."""
    mt = _make_tuning()
    d = PIDParams()
    src = mt.PID_PY.read_text()
    assert mt.write_defaults(src, d.Kp, d.Ki, d.Kd) == src
    other = mt.write_defaults(src, 1.0, 2.0, 3.0)
    changed = [a for a, b in zip(src.splitlines(), other.splitlines(), strict=True) if a != b]
    assert len(changed) == 3 and {"        1.0,", "        2.0,", "        3.0,"} == set(
        mt.write_defaults(src, 1.0, 2.0, 3.0).splitlines()
    ) & {"        1.0,", "        2.0,", "        3.0,"}
    rob = mt.ROBUSTNESS.read_text()
    block = rob[rob.index(mt.BEGIN) : rob.index(mt.END) + len(mt.END)]
    assert mt.write_block(rob, block) == rob


def test_simc_default_meets_every_criterion_by_independent_runs(case, simc):
    c = simc.settings.criteria
    # the rule: the first factor of tau_c_factors, in order, that meets every criterion
    tried = simc.tau_c_tried
    assert simc.feasible and tried[-1][1] and not any(ok for _, ok in tried[:-1])
    assert [f for f, _ in tried] == list(simc.settings.tau_c_factors[: len(tried)])
    traj, m = evaluate(_with(case, simc.params))
    for suffix, ev in zip(("", "_down"), traj.events, strict=True):
        assert abs(m["steady_state_error_N" + suffix]) <= c.ss_tol * abs(ev.F_to - ev.F_from)
        assert m["oscillation_count" + suffix] <= c.max_oscillations
    assert _passes(case, scaled(simc.params, c.gain_margin), c)
    assert _passes(_delayed(case), simc.params, c)
    # negative control: a tighter tau_c fails a criterion, by an ordinary run (the one tried
    # before, or a quarter of theta when the first factor tried already met them)
    f = tried[-2][0] if len(tried) > 1 else 0.25
    th = simc.ultimate.pu / 4.0
    kc, ti = simc_pi(simc.model.k_prime, th, f * th)
    hotter = parallel(simc.params, kc, ti, 0.0)
    assert not (_passes(case, scaled(hotter, c.gain_margin), c)
                and _passes(_delayed(case), hotter, c))  # fmt: skip


def test_ultimate_gain_brackets_the_onset_of_a_sustained_oscillation(case, simc):
    """The P-only loop at the bracket's lower end settles, at its upper end it keeps
    oscillating, with the measured period (independent runs, own detector)."""
    from ehbench.tune.rules import p_only

    u = simc.ultimate

    def hold_amp(kp):
        traj, _ = evaluate(_with(case, p_only(simc.params, kp)))
        t, fm = traj["t"], traj["F_m"]
        w = (t > 0.45) & (t < 0.6 - 0.07)
        y = fm[w] - np.polyval(np.polyfit(t[w], fm[w], 1), t[w])
        return np.ptp(y) / 2

    assert hold_amp(0.9 * u.ku_lo) < 1.0  # N: decayed
    assert hold_amp(1.1 * u.ku_hi) > 6.0  # N: sustained (0.2 % of the 3 kN step)
    assert 0.005 < u.pu < 0.02


def test_tyreus_luyben_gains_are_the_closed_form_of_the_measured_ultimate_point(tyreus):
    u = tyreus.ultimate
    p = tyreus.params
    assert p.Kp == pytest.approx(u.ku / 2.2, rel=1e-12)
    assert p.Kp / p.Ki == pytest.approx(2.2 * u.pu, rel=1e-12)
    assert p.Kd / p.Kp == pytest.approx(u.pu / 6.3, rel=1e-12)


# --- the rules on an exact integrator with delay ------------------------------------------


def _ipd_record(k_prime, theta, kp, ts=1e-3, n=120, sub=200, step=3000.0, k_step=20):
    """A sampled P loop on k' e^{-theta s}/s: u[k] = kp (F_d[k] - F(t_k)), held; F by
    fine Euler (exact for a held input between switching instants)."""
    dt = ts / sub
    t = np.arange(n) * ts
    u = np.zeros(n)
    f_samples = np.zeros(n)
    f = 0.0
    for k in range(n):
        f_samples[k] = f
        u[k] = kp * ((step if k >= k_step else 0.0) - f)
        for j in range(sub):
            tj = k * ts + j * dt
            kd = int(np.floor((tj - theta) / ts + 1e-9))
            f += k_prime * (u[kd] if kd >= 0 else 0.0) * dt
    return t, u, f_samples


@pytest.mark.parametrize("theta", [0.6e-3, 2.3e-3])
def test_fit_ipd_returns_the_known_plant(theta):
    k_prime = 5.5e7
    t, u, y = _ipd_record(k_prime, theta, kp=0.2 / (k_prime * 2e-3))
    m = fit_ipd(t, u, y, 0.019, 0.1, 0.01, 1e-5)
    assert m.k_prime == pytest.approx(k_prime, rel=5e-3)
    assert m.theta == pytest.approx(theta, abs=2e-5)
    assert m.residual < 1e-3


def test_fit_ipd_negative_control_a_lag_is_no_delay():
    """A plant with a first-order lag instead of the delay: the fitted model misfits
    (residual 10x the exact case's) and its theta is not the lag."""
    k_prime, tau, ts = 5.5e7, 2.3e-3, 1e-3
    t = np.arange(120) * ts
    u = np.where(t >= 0.02, 1e-3, 0.0)
    x = np.zeros_like(t)  # lagged input, exact for a held input
    for k in range(1, t.size):
        x[k] = u[k - 1] + (x[k - 1] - u[k - 1]) * np.exp(-ts / tau)
    y = k_prime * np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * ts)])
    m = fit_ipd(t, u, y, 0.019, 0.1, 0.01, 1e-5)
    assert m.residual > 1e-3


def test_simc_and_tyreus_luyben_closed_forms():
    k, th = 5.5e7, 2.3e-3
    kc, ti = simc_pi(k, th, th)
    assert kc == pytest.approx(1.0 / (2.0 * k * th), rel=1e-15) and ti == pytest.approx(8 * th)
    kc2, ti2 = simc_pi(k, th, 2 * th)
    assert kc2 == pytest.approx(1.0 / (3.0 * k * th)) and ti2 == pytest.approx(12 * th)
    assert tyreus_luyben(3.0, 0.01) == pytest.approx((3.0 / 2.2, 0.022, 0.01 / 6.3))
    p = parallel(PIDParams(), kc, ti, 1e-3)
    assert (p.Kp, p.Ki, p.Kd) == pytest.approx((kc, kc / ti, kc * 1e-3))
    # the IPD model's ultimate point: |G(j w_u)| Ku = 1 at the -180 deg crossing
    m = IPDModel(k, th, 0.0, 0.0, 0.0)
    w_u = 2 * math.pi / m.pu
    assert -90.0 - math.degrees(w_u * th) == pytest.approx(-180.0)
    assert m.ku * k / w_u == pytest.approx(1.0)


def test_lsfi_defaults_are_the_tuned_poles_of_the_comparison_spec(tuned_lsfi):
    d = LSFIParams()
    assert d.design == "poles" and d.gain_scale == 1.0
    assert d.wn == pytest.approx(tuned_lsfi.params.wn, rel=1e-9)
    assert d.zeta == pytest.approx(tuned_lsfi.params.zeta, rel=1e-9)


# --- pieces ---------------------------------------------------------------------------------


def test_violation_grades_each_criterion():
    c = Criteria()
    ok = Evaluation(1.0, 0.001, 2.0, "ok", 2.0, 2.0, "ok", 0.0, "ok")
    assert ok.feasible(c) and ok.violation(c) == 0.0
    assert dataclasses.replace(ok, ss_error_frac=0.003).violation(c) == pytest.approx(0.5)
    assert dataclasses.replace(ok, oscillations=4.0).violation(c) == pytest.approx(2.0)
    assert dataclasses.replace(ok, margin=2.0**0.5).violation(c) == pytest.approx(0.5)
    assert dataclasses.replace(ok, delay_oscillations=3.0).violation(c) == 1.0
    assert dataclasses.replace(ok, delay_status="unstable: x").violation(c) == 1.0
    assert dataclasses.replace(ok, delay_status="unstable: x").violation(
        Criteria(delay_margin=0)) == 0.0  # fmt: skip


def test_scaled_multiplies_the_feedback_gains_only():
    p = PIDParams(Kp=1.0, Ki=2.0, Kd=3.0, tau_d=4e-3)
    q = scaled(p, 2.0)
    assert (q.Kp, q.Ki, q.Kd, q.tau_d) == (2.0, 4.0, 6.0, 4e-3)
    assert scaled(LSFIParams(), 2.0).gain_scale == 2.0


def test_a_case_with_a_delay_leaves_no_room_for_the_delay_margin(case):
    with pytest.raises(SpecError, match=r"^sim\.delay:"):
        check_case(_delayed(case), Criteria())
    check_case(_delayed(case), Criteria(delay_margin=0))


def test_itae_weights_late_errors_by_time():
    from ehbench.reference import SmoothStep
    from ehbench.sim.simulate import CHANNELS, Trajectory

    ref = SmoothStep(F0=0.0, F1=100.0, t0=0.1, T=0.01)
    t = np.linspace(0.0, 0.5, 501)
    data = np.zeros((t.size, len(CHANNELS)))
    data[:, CHANNELS.index("t")] = t
    data[:, CHANNELS.index("F_d")] = 10.0  # |e| = 10 N everywhere, F = 0
    traj = Trajectory(data, "ok", t.size, ref.steps())
    t_w = ref.steps()[0].t0 - ref.steps()[0].half_width
    t1 = t[t >= t_w][0]  # the window is sampled; the trapezoid is exact for a linear t
    assert itae(traj) == pytest.approx(10.0 * ((0.5 - t_w) ** 2 - (t1 - t_w) ** 2) / 2,
                                       rel=1e-12)  # fmt: skip


# --- records and the command ------------------------------------------------------------------


def test_result_yaml_is_a_controller_section_a_spec_accepts(tuned, tuned_lsfi):
    for r, cls in ((tuned, PIDParams), (tuned_lsfi, LSFIParams)):
        doc = yaml.safe_load(result_yaml(r, "header line", {"date": "x"}))
        ctl = dict(doc["controller"])
        ctl.pop("kind")
        rebuilt = merge(cls, ctl, "controller")
        assert dataclasses.replace(rebuilt, model=r.params.model) == r.params
        rec = doc["tuning"]
        assert rec["criteria"]["feasible"] is True
        assert rec["criteria"]["gain_margin_required"] == 2.0
        assert rec["provenance"] == {"date": "x"}
        assert rec == result_dict(r, {"date": "x"})["tuning"]


def test_cli_tune_writes_the_yaml_with_its_provenance(tmp_path, tuned_lsfi):
    out = tmp_path / "lsfi.yaml"
    res = CliRunner().invoke(app, ["tune", str(COMPARISON), "--controller", "lsfi",
                                   "--out", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    doc = yaml.safe_load(out.read_text())
    assert doc["controller"]["wn"] == list(tuned_lsfi.params.wn)
    assert out.read_text().startswith("# ehbench tune ")
    prov = doc["tuning"]["provenance"]
    assert prov["rig_preset"] == "paper" and prov["spec"] == "comparison"
    assert prov["command"].endswith("--controller lsfi")
    assert yaml.safe_load(res.stdout) == doc


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--controller", "smc"], "--controller 'smc'"),
     (["--controller", "pid", "--set", "rig.valve.Cvx=1"], "rig.valve.Cvx"),
     (["--controller", "pid", "--set", "sim.delay=1"], "sim.delay"),
     (["--controller", "lsfi", "--rule", "simc"], "--rule 'simc'"),
     (["--controller", "pid", "--rule", "ziegler"], "--rule 'ziegler'")],
)  # fmt: skip
def test_cli_tune_bad_input_is_one_line_exit_2(args, message):
    res = CliRunner().invoke(app, ["tune", str(COMPARISON), *args])
    assert res.exit_code == 2
    assert message in res.output
    assert len(res.output.strip().splitlines()) == 1
