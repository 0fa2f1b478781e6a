"""Sensor-noise ensembles (issue 21): the ``noise`` block of a group (ehbench.study.noise), the
ensemble metrics (ehbench.analysis.ensemble), the claims per seed and on the mean
(ehbench.analysis.claims.noisy), and the nominal NLC's overshoot on the ensemble mean."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from ehbench.analysis import claims as cl
from ehbench.analysis.claims.noisy import evaluate_noisy, noisy_sets, parse_noisy
from ehbench.analysis.ensemble import Ensemble, Family, ensemble, families
from ehbench.core.strict import SpecError
from ehbench.sim.evaluate import evaluate
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.sim.verdict import run_verdict
from ehbench.store import RunRecord
from ehbench.study.groups import expand
from ehbench.study.noise import family_label
from ehbench.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]

BASE = """\
name: t
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.2 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.3 s}
groups:
  ko:
    vary: {controller.k_o: [500, 750]}
"""
NOISY = """\
  ko_noisy:
    set: {rig.sensors.p_noise: 20 kPa, rig.sensors.x_noise: 1 um}
    noise: NOISE
    vary: {controller.k_o: [500, 750]}
"""


def _load(tmp_path: Path, text: str):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return load_spec(path)


# --- the noise block ------------------------------------------------------------------------


def test_noise_block_repeats_each_case_over_its_seeds(tmp_path: Path) -> None:
    plain = expand(_load(tmp_path, BASE))
    cases = expand(_load(tmp_path, BASE + NOISY.replace("NOISE", "{seeds: 3, seed: 5}")))
    assert [c.run_id for c in cases[:2]] == [c.run_id for c in plain]  # noise-free: unchanged
    noisy = [c for c in cases if c.study == "ko_noisy"]
    assert len(noisy) == 6
    assert [c.case.sim.seed for c in noisy] == [5, 6, 7, 5, 6, 7]
    assert [c.position for c in noisy] == list(range(6))
    assert len({c.run_id for c in noisy}) == 6  # the seed is in the run id (content hash)
    assert all(c.run_id == c.case.run_id() for c in noisy)
    assert noisy[1].label == "ko_noisy: k_o=500, seed=6"
    assert dict(noisy[1].params)["sim.seed"] == 6 and dict(noisy[1].given)["sim.seed"] == 6
    assert family_label(noisy[1].label) == "ko_noisy: k_o=500"
    assert noisy[0].case.rig.sensors.p_noise == 20e3


@pytest.mark.parametrize(
    ("noise", "message"),
    [
        ("{seeds: 0}", "groups.ko_noisy.noise.seeds: expected an integer >= 1, got 0"),
        ("{seeds: -2}", "groups.ko_noisy.noise.seeds: expected an integer >= 1, got -2"),
        ("{seeds: 2.5}", "groups.ko_noisy.noise.seeds: expected an integer >= 1, got 2.5"),
        ("{seeds: true}", "groups.ko_noisy.noise.seeds: expected an integer >= 1, got True"),
        ("{seeds: 2, seed: -1}", "groups.ko_noisy.noise.seed: expected an integer >= 0, got -1"),
        ("{seed: 1}", "groups.ko_noisy.noise.seeds: missing"),
        ("{seeds: 2, runs: 3}", "groups.ko_noisy.noise.runs: unknown key"),
        ("8", "groups.ko_noisy.noise: expected a mapping"),
    ],
)
def test_bad_noise_block(tmp_path: Path, noise: str, message: str) -> None:
    with pytest.raises(SpecError, match="^" + message.replace("(", r"\(").replace(")", r"\)")):
        expand(_load(tmp_path, BASE + NOISY.replace("NOISE", noise)))


def test_noise_block_on_noise_free_sensors_is_refused(tmp_path: Path) -> None:
    text = BASE + NOISY.replace("NOISE", "{seeds: 2}").replace(
        "rig.sensors.p_noise: 20 kPa, rig.sensors.x_noise: 1 um", "rig.sensors.p_quant: 530 Pa"
    )
    with pytest.raises(SpecError, match=r"^groups.ko_noisy.noise: 'ko_noisy: k_o=500' has "):
        expand(_load(tmp_path, text))


def test_noise_block_conflicts_with_a_seed_of_the_group(tmp_path: Path) -> None:
    text = BASE + NOISY.replace("NOISE", "{seeds: 2}").replace("{rig.", "{sim.seed: 3, rig.")
    with pytest.raises(SpecError, match=r"^groups.ko_noisy.set.sim.seed: conflicts with"):
        expand(_load(tmp_path, text))


def test_robustness_spec_has_the_noisy_groups() -> None:
    cases = expand(load_spec(ROOT / "experiments" / "robustness.yaml"))
    noisy = [c for c in cases if c.study.endswith("_noisy")]
    plain = {c.study for c in cases if not c.study.endswith("_noisy")}
    assert {parse_noisy(c.study) for c in noisy} <= {
        (g, s) for g in cl.CLAIM_GROUPS for s in ("", "_alt")
    }
    for c in noisy:  # identify.yaml's transducers, 8 seeds
        s = c.case.rig.sensors
        assert (s.p_noise, s.x_noise, s.p_quant) == (20e3, 1e-6, 530.0)
        assert c.study[: -len("_noisy")] in plain
    per_family = {}
    for c in noisy:
        per_family.setdefault((c.study, family_label(c.label)), set()).add(c.case.sim.seed)
    assert set(map(frozenset, per_family.values())) == {frozenset(range(8))}


# --- the ensemble ---------------------------------------------------------------------------


def _records(study: str, cases, label: str) -> tuple[list[RunRecord], dict]:
    """Simulate each case; its RunRecord (seed in params) and its trajectory by run id."""
    recs, trajs = [], {}
    for k, case in enumerate(cases):
        traj, metrics = evaluate(case)
        rid = case.run_id()
        trajs[rid] = (traj, case)
        recs.append(
            RunRecord(
                rid,
                study,
                k,
                f"{label}, seed={case.sim.seed}",
                case.controller_kind,
                {"sim.seed": case.sim.seed},
                {"sim.seed": case.sim.seed},
                traj.status,
                "",
                metrics,
                run_verdict(traj, case),
            )  # fmt: skip
        )
    return recs, trajs


def _ensemble(fam: Family, trajs: dict) -> Ensemble:
    from ehbench.sim.trajectory import CHANNELS

    def trajectory(rid: str) -> dict:
        traj = trajs[rid][0]
        return {c: traj[c] for c in CHANNELS}

    def info(rid: str) -> dict:
        traj = trajs[rid][0]
        return {"n_planned": traj.n_planned, "traces": {"step": 1}}

    return ensemble(fam, trajectory, lambda rid: trajs[rid][1].to_dict(), info)


def test_ensemble_of_identical_runs_is_the_run(tmp_path: Path) -> None:
    """Noise-free 'seeds' give the same run: the ensemble's metrics are that run's (to
    rounding of the mean of equal numbers), its jitter is zero."""
    base = load_spec(ROOT / "experiments" / "robustness.yaml").base
    cases = [dataclasses.replace(base, sim=dataclasses.replace(base.sim, seed=s)) for s in (0, 1)]
    recs, trajs = _records("g_noisy", cases, "g_noisy")
    (fam,) = families(recs)
    e = _ensemble(fam, trajs)
    for k in ALL_METRIC_KEYS:
        a, b = e.record.metrics[k], recs[0].metrics[k]
        assert (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
        assert e.spread[k][0] == e.spread[k][2] or math.isnan(b)
    assert e.jitter["jitter_rms_N"] == 0.0 and e.jitter["jitter_p2p_N"] == 0.0
    assert e.record.verdict == recs[0].verdict


N_SEEDS = 8
#: The stated bound of the test below, from the noise alone (not fitted to the result): the
#: ensemble mean keeps 1/sqrt(N) of the noise-driven force (rms sigma_J / sqrt(N), sigma_J the
#: measured jitter); the largest of some hundred correlated samples of a Gaussian stays below
#: 5 of its sigmas (P < 1e-4 per sample), so the mean's overshoot may exceed the noise-free
#: one by at most 5 sigma_J / sqrt(N), in % of the step. (Measured when it was written: an
#: excess of about 2.7 sigma_J / sqrt(N); a single seed's about 7 sigma_J / sqrt(N).)
SIGMAS = 5.0


def test_ensemble_mean_overshoot_of_nominal_nlc_is_the_noise_free_one() -> None:
    """Done-when of issue 21: with identify.yaml's transducers, the ensemble-mean overshoot of
    the nominal NLC is within the noise-free value plus the stated bound, while a single
    seed's peak exceeds it (the noise, fed back through the pressure transducers, is what a
    single seed's "overshoot" measures)."""
    base = load_spec(ROOT / "experiments" / "robustness.yaml").base
    step = abs(base.reference.F1 - base.reference.F0)
    rig = dataclasses.replace(
        base.rig,
        sensors=dataclasses.replace(base.rig.sensors, p_noise=20e3, x_noise=1e-6, p_quant=530.0),
    )
    free_os = evaluate(base)[1]["overshoot_pct"]
    noisy = dataclasses.replace(base, rig=rig)
    cases = [
        dataclasses.replace(noisy, sim=dataclasses.replace(noisy.sim, seed=s))
        for s in range(N_SEEDS)
    ]
    recs, trajs = _records("comparison_noisy", cases, "comparison_noisy: kind=nlc")
    (fam,) = families(recs)
    e = _ensemble(fam, trajs)
    sigma_j = e.jitter["jitter_rms_N"]
    assert sigma_j > 0
    bound = SIGMAS * sigma_j / math.sqrt(N_SEEDS) / step * 100.0  # [% of the step]
    mean_os = e.record.metrics["overshoot_pct"]
    seed_os = [r.metrics["overshoot_pct"] for r in recs]
    assert mean_os <= free_os + bound, (mean_os, free_os, bound)
    assert max(seed_os) > free_os + bound, (seed_os, free_os, bound)  # a seed can exceed it
    assert e.spread["overshoot_pct"][2] == max(seed_os)
    assert e.record.verdict == "ok"


def test_jitter_rms_recovers_a_known_noise() -> None:
    """White noise of known sd added to one trajectory N times: jitter_rms (with the
    sqrt(N / (N - 1)) correction) within 5 % of the sd; the mean's metrics near the clean run's."""
    base = load_spec(ROOT / "experiments" / "robustness.yaml").base
    traj, metrics = evaluate(base)
    rng = np.random.default_rng(1)
    sd, n = 10.0, 8
    trajs, recs = {}, []
    from ehbench.sim.simulate import CHANNELS, Trajectory

    for k in range(n):
        data = traj.data.copy()
        data[:, CHANNELS.index("F")] += sd * rng.standard_normal(data.shape[0])
        rid = f"r{k}"
        trajs[rid] = (Trajectory(data, "ok", traj.n_planned, traj.events), base)
        recs.append(RunRecord(rid, "x_noisy", k, f"x_noisy, seed={k}", "nlc", {"sim.seed": k},
                              {"sim.seed": k}, "ok", "", metrics, "ok"))  # fmt: skip
    (fam,) = families(recs)
    e = _ensemble(fam, trajs)
    assert e.jitter["jitter_rms_N"] == pytest.approx(sd, rel=0.05)
    assert e.jitter["jitter_rms_N_down"] == pytest.approx(sd, rel=0.05)
    assert e.record.metrics["lag_s"] == pytest.approx(metrics["lag_s"], abs=2e-4)


# --- the claims per seed and on the mean ------------------------------------------------------


def _rec(rid: str, study: str, label: str, os_: float, seed: int | None = None) -> RunRecord:
    params = {} if seed is None else {"sim.seed": seed}
    m = dict.fromkeys(ALL_METRIC_KEYS, 0.0) | {"overshoot_pct": os_}
    return RunRecord(rid, study, 0, label, "nlc", params, dict(params), "ok", "", m, "ok")


def test_claims_on_the_mean_and_k_of_n_seeds() -> None:
    """C1 (NLC overshoot <= 2 %) on 4 seeds of which 2 overshoot by more: '2 of 4 seeds';
    on the mean (1.2 %) it holds; a negative control: a mean at 2.5 % does not."""
    seeds_os = [0.5, 2.5, 1.0, 3.0]
    free = [_rec("f", "comparison", "comparison: kind=nlc", 0.01)]
    recs = [
        _rec(f"s{k}", "comparison_noisy", f"comparison_noisy: kind=nlc, seed={k}", v, k)
        for k, v in enumerate(seeds_os)
    ]
    (fam,) = families(recs + free)
    for mean_os, verdict in ((1.2, "holds"), (2.5, "does not hold")):
        ens = [Ensemble(fam, _rec("m", fam.study, fam.label, mean_os), {})]
        sets = cl.split_sets(free + recs)
        assert set(sets) == {""}  # the noisy groups are no noise-free claim set
        res = evaluate_noisy(noisy_sets(free + recs, ens, {}, sets))
        c1 = next(c for c in res[""] if c.id == "C1")
        assert (c1.k, c1.n, c1.seeds_text()) == (2, 4, "2 of 4 seeds")
        assert c1.mean.verdict == verdict
        assert [r.holds for r in c1.seeds] == [v <= cl.C1_MAX_OVERSHOOT for v in seeds_os]


def test_parse_noisy() -> None:
    assert parse_noisy("ko_noisy") == ("ko", "")
    assert parse_noisy("comparison_alt_noisy") == ("comparison", "_alt")
    assert parse_noisy("ko") is None and parse_noisy("other_noisy") is None
    assert parse_noisy("ko@x_noisy") is None


# --- end to end: run, resume, report ------------------------------------------------------

E2E = """\
name: e2e
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.25 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.45 s}
groups:
  comparison:
    mode: zip
    vary: {controller.kind: [nlc, pid, lsfi]}
  comparison_noisy:
    mode: zip
    set: {rig.sensors.p_noise: 20 kPa, rig.sensors.x_noise: 1 um, rig.sensors.p_quant: 530 Pa}
    noise: {seeds: 3}
    vary: {controller.kind: [nlc, pid, lsfi]}
"""


def test_noisy_study_runs_resumes_and_reports(tmp_path: Path) -> None:
    """A study with a noise block: 3 + 9 runs stored as ordinary runs (a rerun skips them
    all), and the report's claims.md and page show the noise-free verdict, the verdict on the
    noisy mean and 'k of 3 seeds' for every claim, and the nominal NLC's noise figure."""
    from ehbench import store
    from ehbench.report.build import build_report
    from ehbench.study import runner

    spec = _load(tmp_path, E2E)
    out = tmp_path / "e2e.h5"
    first = runner.run_study(spec, out, runner.RunOptions(1))
    assert (first.n_run, first.n_unique) == (12, 12)
    again = runner.run_study(spec, out, runner.RunOptions(1))
    assert (again.n_run, again.n_skipped) == (0, 12)
    recs = store.read_table(out)
    assert sorted(r.params["sim.seed"] for r in recs if r.study == "comparison_noisy") == [
        0, 0, 0, 1, 1, 1, 2, 2, 2,
    ]  # fmt: skip
    summary = build_report(out, tmp_path / "report")
    md = (tmp_path / "report" / "claims.md").read_text()
    section = md.split("## Claims under sensor noise", 1)[1]
    rows = [ln for ln in section.splitlines() if ln.startswith("| C")]
    assert len(rows) == len(cl.CLAIMS)
    for ln in rows:
        cells = [c.strip() for c in ln.strip("|").split(" | ")]
        assert cells[2] in ("holds", "does not hold", "undecided")  # noise-free
        assert cells[3] in ("holds", "does not hold", "undecided")  # noisy mean
        assert re.fullmatch(r"\d of 3 seeds(, \d undecided)?", cells[4]), cells[4]
    assert "Ensemble metrics of the noisy groups" in section
    page = (tmp_path / "report" / "index.html").read_text()
    assert "Claims under sensor noise" in page and "of 3 seeds" in page
    assert (tmp_path / "report" / "noise_nominal.png").is_file()
    assert not any("group_comparison_noisy" in p.name for p in summary.files)


def test_ensemble_of_a_family_with_a_bad_seed_or_no_traces() -> None:
    """A seed that is not ok makes the ensemble that status with NaN metrics (its claims
    undecided); runs without traces give 'no_traces'; the spread still comes from the seeds."""
    m = dict.fromkeys(ALL_METRIC_KEYS, 1.0)
    ok = [RunRecord(f"r{k}", "x_noisy", k, f"x_noisy, seed={k}", "nlc", {"sim.seed": k},
                    {"sim.seed": k}, "ok", "", m, "ok") for k in range(2)]  # fmt: skip
    bad = dataclasses.replace(ok[1], status="unstable: piston at an end stop", verdict="unstable")

    def no_traces(rid: str) -> dict:
        raise ValueError(f"run {rid}: stored without traces (--traces none)")

    (fam,) = families([ok[0], bad])
    e = ensemble(fam, no_traces, no_traces, no_traces)
    assert e.record.status == bad.status and e.record.verdict == "unstable"
    assert all(math.isnan(v) for v in e.record.metrics.values())
    assert "seed 1" in e.record.message
    (fam,) = families(ok)
    e = ensemble(fam, no_traces, no_traces, no_traces)
    assert e.record.status == "no_traces" and "--traces none" in e.record.message
    assert e.spread["lag_s"] == (1.0, 1.0, 1.0)
    assert e.record.params == {} and e.record.label == "x_noisy"
