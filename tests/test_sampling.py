"""Sampled groups (ehbench.study.sampling): the distributions against their analytic moments,
samples as a pure function of (group, seed, n), Monte Carlo cases through the study expansion
and the runner (same seed: identical cases and metrics; another seed: different), strict errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ehbench.core.strict import SpecError
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import TraceOptions, read_table
from ehbench.study.groups import expand, parse_groups
from ehbench.study.runner import RunOptions, run_study
from ehbench.study.sampling import Distribution, key_stream, monte_carlo_matrix, open_uniform
from ehbench.study.spec import load_spec

BASE = """\
name: t
rig: {preset: paper}
controller:
  kind: nlc
  k_o: 750 1/s
  model: {beta_e: 850 MPa, Cv: 2.75 cm^3/(s*mA*MPa^0.5), C_L: 0.5 cm^3/(s*MPa)}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.05 s, t_off: 0.15 s, T: 0.02 s}
sim: {Ts: 1 ms, duration: 0.2 s}
"""
MC = """\
groups:
  mc:
    kind: monte_carlo
    n: {n}
    seed: {seed}
    sample:
      rig.actuator.beta_e: {{dist: normal, mean: 850 MPa, sd: 85 MPa}}
      controller.model.Cv:
        {{dist: uniform, low: 2.2 cm^3/(s*mA*MPa^0.5), high: 3.3 cm^3/(s*mA*MPa^0.5)}}
      rig.specimen.K_s: {{dist: lognormal, median: 5 MN/m, sigma: 0.2}}
      controller.model.beta_e:
        {{dist: truncated_normal, mean: 1.0, sd: 0.3, low: 0.8, high: 1.3, scale: true}}
"""
CV = 1e-6 / (1e-3 * 1e6**0.5)  # 1 cm^3/(s mA MPa^0.5) in m^3/(s A Pa^0.5), by hand


def _load(tmp_path: Path, text: str, overrides=()):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return load_spec(path, list(overrides))


def _mc(tmp_path: Path, n=6, seed=1, overrides=()):
    return _load(tmp_path, BASE + MC.format(n=n, seed=seed), overrides)


def _dist(name: str, **params: float) -> Distribution:
    return Distribution("rig.actuator.beta_e", name, tuple(params.items()))


# --- the distributions -------------------------------------------------------------------

N_BIG = 40_000


def _draw(d: Distribution, seed: int = 7) -> np.ndarray:
    return monte_carlo_matrix((d,), N_BIG, seed)[:, 0]


def test_open_uniforms_are_inside_the_open_interval_and_uniform():
    u = open_uniform(key_stream(3, "k"), N_BIG)
    assert u.min() > 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 4 * math.sqrt(1 / 12 / N_BIG)
    assert np.histogram(u, bins=10, range=(0, 1))[0].min() > 0.09 * N_BIG


def test_normal_and_uniform_moments():
    x = _draw(_dist("normal", mean=850e6, sd=85e6))
    assert abs(x.mean() - 850e6) < 4 * 85e6 / math.sqrt(N_BIG)
    assert abs(x.std(ddof=1) / 85e6 - 1) < 0.02
    y = _draw(_dist("uniform", low=2.0, high=5.0))
    assert 2.0 < y.min() and y.max() < 5.0
    assert abs(y.mean() - 3.5) < 4 * 3 / math.sqrt(12 * N_BIG)
    assert abs(y.var(ddof=1) / (9 / 12) - 1) < 0.03


def test_lognormal_median_and_log_sd():
    x = _draw(_dist("lognormal", median=5e6, sigma=0.2))
    assert x.min() > 0
    assert abs(np.median(x) / 5e6 - 1) < 0.01
    assert abs(np.log(x).std(ddof=1) / 0.2 - 1) < 0.02


def test_truncated_normal_stays_inside_with_the_analytic_mean():
    mu, sd, lo, hi = 1.0, 0.3, 0.8, 1.3
    x = _draw(_dist("truncated_normal", mean=mu, sd=sd, low=lo, high=hi))
    assert lo <= x.min() and x.max() <= hi
    a, b = (lo - mu) / sd, (hi - mu) / sd
    pdf = [math.exp(-z * z / 2) / math.sqrt(2 * math.pi) for z in (a, b)]
    cdf = [0.5 * (1 + math.erf(z / math.sqrt(2))) for z in (a, b)]
    mean = mu + sd * (pdf[0] - pdf[1]) / (cdf[1] - cdf[0])  # the textbook formula
    assert abs(x.mean() - mean) < 4 * x.std() / math.sqrt(N_BIG)


#: (a, b) in standard deviations: every branch of scipy's truncnorm ppf (a < 0 or not; the
#: mass left of 0, right of 0 or across it), narrow, wide and far in the tails
TRUNC_AB = [(-2, 2), (-3, -1), (0.5, 3), (0, 1), (-1, 0), (-0.2, 0.2), (-8, -7), (7, 9),
            (-1e-3, 5), (1e-9, 1), (-0.6667, 1.0)]  # fmt: skip


@pytest.mark.parametrize(("a", "b"), TRUNC_AB)
def test_truncated_normal_ppf_is_bitwise_scipy_stats(a, b):
    """sampling.truncnorm_ppf (scipy.special only) against scipy.stats.truncnorm.ppf, bit
    for bit, on open uniforms of several lengths and locations/scales; negative control:
    the next float of loc differs."""
    from scipy import stats

    from ehbench.study.sampling import truncnorm_ppf

    rng = key_stream(5, f"{a},{b}")
    for n in (1, 7, 1000):
        q = open_uniform(rng, n)
        for loc, sd in ((0.0, 1.0), (850e6, 60e6), (1.0, 0.1)):
            ref = stats.truncnorm.ppf(q, a, b, loc=loc, scale=sd)
            got = truncnorm_ppf(q, a, b, loc, sd)
            assert got.shape == ref.shape and got.tobytes() == ref.tobytes()
        nudged = truncnorm_ppf(q, a, b, math.nextafter(1.0, 2.0), 0.1)
        assert nudged.tobytes() != truncnorm_ppf(q, a, b, 1.0, 0.1).tobytes()


def test_sampling_every_distribution_leaves_scipy_stats_unimported():
    """scipy.stats costs a parent about half a second to import; drawing a Monte Carlo
    design needs scipy.special only."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from ehbench.study.sampling import Distribution, monte_carlo_matrix\n"
        "ds = [Distribution('k', 'normal', (('mean', 1.0), ('sd', 0.1))),\n"
        "      Distribution('k', 'lognormal', (('median', 1.0), ('sigma', 0.1))),\n"
        "      Distribution('k', 'uniform', (('low', 1.0), ('high', 2.0))),\n"
        "      Distribution('k', 'truncated_normal', (('mean', 1.0), ('sd', 0.1),\n"
        "                   ('low', 0.8), ('high', 1.2)))]\n"
        "monte_carlo_matrix(tuple(ds), 100, 1)\n"
        "print('scipy.stats' in sys.modules, 'scipy.special' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]


# --- purity -----------------------------------------------------------------------------


def _matrix(tmp_path, n=6, seed=1, overrides=()):
    (group,) = parse_groups(_mc(tmp_path, n, seed, overrides))
    return group.design.matrix()


def test_samples_are_a_pure_function_of_group_seed_and_n(tmp_path):
    a, b = _matrix(tmp_path), _matrix(tmp_path)
    assert a.shape == (6, 4) and np.array_equal(a, b)
    assert not np.any(_matrix(tmp_path, seed=2) == a)  # another seed: every value differs
    longer = _matrix(tmp_path, n=20)
    assert np.array_equal(longer[:6], a)  # a larger n extends the sample


def test_blocked_draws_are_bitwise_one_draw(tmp_path, monkeypatch):
    """Monte Carlo columns are drawn in blocks (bounded temporaries); the values are the
    bits of one vectorised draw of the whole column, for every distribution, across block
    edges and a short last block (negative control: another seed differs)."""
    from ehbench.study import sampling

    (group,) = parse_groups(_mc(tmp_path, n=1001))
    whole = group.design.matrix()
    monkeypatch.setattr(sampling, "MC_BLOCK", 64)
    blocked = group.design.matrix()
    assert np.array_equal(whole.view(np.int64), blocked.view(np.int64))
    for j, d in enumerate(group.design.dists):
        one = d.ppf(open_uniform(key_stream(group.design.seed, d.key), 1001))
        assert np.array_equal(np.asarray(one).view(np.int64), blocked[:, j].view(np.int64))
    other = sampling.monte_carlo_matrix(group.design.dists, 1001, group.design.seed + 1)
    assert not np.array_equal(other, blocked)


def test_iter_expand_yields_the_cases_of_expand_one_at_a_time(tmp_path):
    from ehbench.study.groups import iter_expand

    spec = _mc(tmp_path, n=30)
    it = iter_expand(spec)
    assert iter(it) is it and not isinstance(it, list)
    assert [c.listing() for c in it] == [c.listing() for c in expand(spec)]


def test_a_key_added_leaves_the_other_columns_unchanged(tmp_path):
    a = _matrix(tmp_path)
    text = (
        BASE
        + MC.format(n=6, seed=1)
        + "      controller.k_o: {dist: uniform, low: 500, high: 1000}\n"
    )
    (group,) = parse_groups(_load(tmp_path, text))
    more = group.design.matrix()
    assert more.shape == (6, 5) and np.array_equal(more[:, :4], a)


def test_mc_cases_carry_the_samples_in_si_and_scale_factors(tmp_path):
    spec = _mc(tmp_path)
    x = parse_groups(spec)[0].design.matrix()
    cases = expand(spec)
    assert [c.position for c in cases] == list(range(6))
    assert len({c.run_id for c in cases}) == 6
    for c, row in zip(cases, x, strict=True):
        case = c.case
        assert case.rig.actuator.beta_e == row[0]
        assert case.controller.model.Cv == row[1]
        assert 2.2 * CV < row[1] < 3.3 * CV  # the unit strings were converted
        assert case.rig.specimen.K_s == row[2]
        assert case.controller.model.beta_e == pytest.approx(row[3] * 850e6, rel=1e-15)
        assert dict(c.given)["controller.model.beta_e"] == {"scale": row[3]}
        assert dict(c.params)["controller.model.beta_e"] == case.controller.model.beta_e


def test_seeded_monte_carlo_is_reproducible_through_the_runner(tmp_path):
    """Same seed: identical run ids and bitwise metrics; another seed: different."""
    opts = RunOptions(n_jobs=1, traces=TraceOptions(mode="none"))
    runs = {}
    for tag, seed in (("a", 1), ("b", 1), ("c", 2)):
        d = tmp_path / tag
        d.mkdir()
        run_study(_mc(d, n=4, seed=seed), d / "r.h5", opts)
        runs[tag] = [(r.run_id, np.array(list(r.metrics.values()))) for r in read_table(d / "r.h5")]
    (ia, ma), (ib, mb), (ic, mc) = (list(zip(*runs[t], strict=True)) for t in "abc")
    assert ia == ib and all(
        np.array_equal(x, y, equal_nan=True) for x, y in zip(ma, mb, strict=True)
    )
    assert not set(ia) & set(ic)
    rise = ALL_METRIC_KEYS.index("rise_time_s")
    assert all(np.isfinite(m[rise]) for m in ma)
    assert any(
        x[rise] != y[rise] for x, y in zip(ma, mc, strict=True)
    )  # the sampled rig changes the runs


# --- strict errors --------------------------------------------------------------------------

GOOD_MC = """\
groups:
  mc:
    kind: monte_carlo
    n: 4
    seed: 1
    sample:
      rig.actuator.beta_e: {dist: normal, mean: 850 MPa, sd: 85 MPa}
"""
GOOD_GSA = """\
groups:
  gsa:
    kind: sensitivity
    method: sobol
    n: 8
    seed: 2
    bounds:
      controller.model.beta_e: [425 MPa, 1275 MPa]
      controller.model.Cv: {scale: [0.8, 1.2]}
"""
E = "rig.actuator.beta_e: {dist: normal, mean: 850 MPa, sd: 85 MPa}"  # the MC key, as written
B = "controller.model.Cv: {scale: [0.8, 1.2]}"  # a sensitivity key, as written
BAD = [
    # (group text, what to replace, by what, the message start)
    (
        GOOD_MC,
        "kind: monte_carlo",
        "kind: monte",
        r"groups\.mc\.kind: 'monte' is not one of grid, monte_carlo",
    ),
    (
        GOOD_MC,
        "n: 4",
        "n: 4\n    vary: {controller.k_o: [1]}",
        r"groups\.mc\.vary: unknown key for a monte_carlo",
    ),
    (GOOD_MC, "n: 4", "n: 0", r"groups\.mc\.n: expected an integer >= 1, got 0"),
    (GOOD_MC, "seed: 1", "seed: 1.5", r"groups\.mc\.seed: expected an integer >= 0"),
    (
        GOOD_MC,
        "seed: 1",
        "seed: 1\n    description: [x]",
        r"groups\.mc\.description: expected a string",
    ),
    (
        GOOD_MC,
        "dist: normal",
        "dist: gauss",
        r"groups\.mc\.sample\.rig\.actuator\.beta_e\.dist: 'gauss' is not one of normal",
    ),
    (GOOD_MC, "sd: 85 MPa", "sd: 0", r"groups\.mc\.sample\.rig\.actuator\.beta_e\.sd: must be > 0"),
    (
        GOOD_MC,
        "sd: 85 MPa",
        "sd: 3 kg",
        r"groups\.mc\.sample\.rig\.actuator\.beta_e\.sd: '3 kg' has units of kg but \[Pa\]",
    ),
    (
        GOOD_MC,
        "sd: 85 MPa",
        "sd: 85 MPa, low: 1",
        r"groups\.mc\.sample\.rig\.actuator\.beta_e\.low: unknown key for normal",
    ),
    (
        GOOD_MC,
        ", sd: 85 MPa",
        "",
        r"groups\.mc\.sample\.rig\.actuator\.beta_e\.sd: missing \(a normal needs mean, sd\)",
    ),
    (GOOD_MC, "scale", "scale", r"groups\.mc\.sample: expected a non-empty mapping"),
    (
        GOOD_MC,
        "beta_e:",
        "beta:",
        r"groups\.mc\.sample\.rig\.actuator\.beta: rig\.actuator\.beta: unknown key",
    ),
    (
        GOOD_MC,
        "rig.actuator.beta_e",
        "sim.substeps",
        r"groups\.mc\.sample\.sim\.substeps: sim\.substeps: a sampled key must be a real-valued",
    ),
    (
        GOOD_MC,
        "rig.actuator.beta_e",
        "controller.kind",
        r"groups\.mc\.sample\.controller\.kind: controller\.kind is a name",
    ),
    (
        GOOD_MC,
        "rig.actuator.beta_e",
        "model.beta_e",
        r"groups\.mc\.sample\.model\.beta_e: expected a dotted key starting with one of rig",
    ),
    (
        GOOD_MC,
        E,
        "rig.specimen.K_s: {dist: uniform, low: 5 MN/m, high: 1 MN/m}",
        r"groups\.mc\.sample\.rig\.specimen\.K_s\.high: must be > low",
    ),
    (
        GOOD_MC,
        "seed: 1",
        "seed: 1\n    set: {rig.actuator.beta_e: 1 GPa}",
        r"groups\.mc\.set\.rig\.actuator\.beta_e: is also sampled in groups\.mc\.sample",
    ),
    (
        GOOD_MC,
        "sd: 85 MPa",
        "sd: 2 GPa",
        r"groups\.mc\.sample\.rig\.actuator\.beta_e\[\d+\]: rig\.actuator\.beta_e: -",
    ),  # a negative draw
    (
        GOOD_MC,
        "seed: 1",
        "seed: 1\n    metrics: [overshoot]",
        r"groups\.mc\.metrics\[0\]: 'overshoot' is not a metric",
    ),
    (
        GOOD_GSA,
        "method: sobol",
        "method: fast",
        r"groups\.gsa\.method: 'fast' is not one of sobol, morris",
    ),
    (GOOD_GSA, "n: 8", "n: 100", r"groups\.gsa\.n: sobol needs a power of 2 base samples"),
    (GOOD_GSA, "n: 8", "n: 8\n    levels: 4", r"groups\.gsa\.levels: is a morris option"),
    (
        GOOD_GSA,
        B,
        "controller.k_o: [1000, 500]",
        r"groups\.gsa\.bounds\.controller\.k_o\[1\]: must be > low",
    ),
    (
        GOOD_GSA,
        B,
        "controller.k_o: [0, 500]",
        r"groups\.gsa\.bounds\.controller\.k_o\[0\]: controller\.k_o: 0\.0 is not > 0",
    ),
    (
        GOOD_GSA,
        B,
        "controller.k_o: [500]",
        r"groups\.gsa\.bounds\.controller\.k_o: expected a list \[low, high\]",
    ),
    (
        GOOD_GSA,
        B,
        "controller.model.Cv: {scale: [-1, 1]}",
        r"groups\.gsa\.bounds\.controller\.model\.Cv\.scale\[0\]: controller\.model\.Cv: -",
    ),
    (GOOD_GSA, "seed: 2", "seed: -1", r"groups\.gsa\.seed: expected an integer >= 0, got -1"),
]


@pytest.mark.parametrize(("group", "old", "new", "message"), BAD)
def test_bad_sampled_groups_name_the_key_path(tmp_path, group, old, new, message):
    text = group.replace(old, new, 1)
    if old == "scale":  # an empty sample mapping
        text = GOOD_MC.split("    sample:")[0] + "    sample: {}\n"
    assert text != group or old == "scale"
    with pytest.raises(SpecError, match="^" + message) as err:
        expand(_load(tmp_path, BASE + text))
    assert "\n" not in str(err.value)


def test_morris_levels_must_be_even_and_errors_cite_the_line(tmp_path):
    text = BASE + GOOD_GSA.replace("method: sobol", "method: morris\n    levels: 3")
    line = str(next(j + 1 for j, ln in enumerate(text.splitlines()) if "levels: 3" in ln))
    with pytest.raises(
        SpecError,
        match=r"^groups\.gsa\.levels: expected an even integer >= 2, got 3 \(line " + line + r"\)$",
    ):
        expand(_load(tmp_path, text))
    missing = BASE + GOOD_MC.replace("    seed: 1\n", "")
    with pytest.raises(
        SpecError, match=r"^groups\.mc\.seed: missing \(a monte_carlo group needs its seed\)"
    ):
        expand(_load(tmp_path, missing))
