"""Intervals of the identification that hold the truth (issue 19).

Fast: one truth other than Table A.1 (the issue's: beta_e 640 MPa, Cv 3.10/2.50/2.95/2.60,
C_L 0.9), the default experiment and noise: every interval holds the truth; negative
controls: the same intervals exclude the Table A.1 values (they are informative), and the
former procedure (noise variance from the holds, intervals from the residuals alone)
excludes the truth. The noise-variance estimator against synthetic white noise.
Slow (``pytest -m slow``): the coverage study of ``benchmarks/bench_identify_coverage.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehbench.identify import identify, load_identify_spec
from ehbench.identify.coverage import TRUTHS, coverage_study
from ehbench.identify.regressors import Record, hold_noise, record_noise

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "identify.yaml"
ISSUE = TRUTHS["issue 19 (640 MPa)"]
PHYSICAL = ("beta_b", "Cv1", "Cv2", "C_Lb", "beta_t", "Cv3", "Cv4", "C_Lt", "beta_e", "Cv",
            "C_L")  # fmt: skip


@pytest.fixture(scope="module")
def issue_runs():
    return {k: identify(load_identify_spec(SPEC, [*ISSUE, *extra]))
            for k, extra in (("record", []), ("hold", ["analysis.noise_from=hold"]))}  # fmt: skip


def _z(row, se: float | None = None) -> float:
    return (row.value - row.truth) / (se or row.se)


def test_every_interval_holds_another_truth(issue_runs):
    """Issue 19's truth, seed 0: all 13 intervals hold it (|z| <= 1.96)."""
    res = issue_runs["record"]
    assert len(res.rows) == 13
    for row in res.rows:
        assert abs(_z(row)) <= res.z, (row.name, _z(row))


def test_intervals_exclude_table_a1(issue_runs):
    """Negative control: the same intervals are narrow enough to reject the Table A.1
    values (beta_e 850 MPa, Cv 2.75, C_L 0.5) that the issue's truth is far from."""
    res = issue_runs["record"]
    for name, a1 in (("beta_e", 850e6), ("Cv", 2.75e-6), ("C_L", 0.5e-12)):
        lo, hi = res.row(name).interval(res.z)
        assert not lo <= a1 <= hi, (name, lo, hi, a1)


def test_former_procedure_excludes_the_truth(issue_runs):
    """Negative control: with the noise variance from the holds (3 % uncertain) and the
    intervals from the residuals alone, the truth falls outside (the issue's table); the
    variance's uncertainty widens them to cover the chamber parameters."""
    res = issue_runs["hold"]
    outside = [r.name for r in res.rows if abs(_z(r, r.se_fit)) > res.z]
    assert {"beta_b", "Cv1", "Cv2", "C_Lb"} <= set(outside), outside
    assert all(abs(_z(res.row(n))) <= res.z for n in PHYSICAL)


def _white(n_rec: int, rng: np.random.Generator, sd: float) -> list[Record]:
    t = np.arange(3000) * 1e-3
    out = []
    for _ in range(n_rec):
        sig = [2e6 * np.sin(2 * np.pi * f * t * (1 + t)) for f in (0.5, 1.0, 1.5, 2.0)]
        p = [s + sd * rng.standard_normal(t.size) for s in sig]
        out.append(Record("r", 1e-3, 0.5, t, np.zeros_like(t), *p, np.zeros_like(t)))
    return out


def test_noise_variance_and_its_uncertainty_on_white_noise():
    """On chirps of 2 MPa plus white noise of 20 kPa: the whole-record estimate's own
    standard error matches its spread over 40 draws within 30 % (a spread estimate from 40
    draws is ~11 % uncertain), its mean is unbiased to 3 of its standard errors, and it is
    several times more precise than the hold estimate (negative control: the holds)."""
    rng = np.random.default_rng(5)
    draws = [(record_noise(_white(3, rng, 20e3)), hold_noise(_white(3, rng, 20e3)))
             for _ in range(40)]  # fmt: skip
    rec = np.array([d[0] for d in draws])
    hold = np.array([d[1] for d in draws])
    spread, se = np.std(rec[:, 0], ddof=1), np.sqrt(np.mean(rec[:, 1]))
    assert abs(spread / se - 1.0) < 0.3, (spread, se)
    assert abs(np.mean(rec[:, 0]) - 4e8) < 3 * se / np.sqrt(40)
    assert np.sqrt(np.mean(hold[:, 1])) > 3 * se


@pytest.mark.slow  # deselected by default (pyproject.toml: -m "not slow")
def test_coverage_study():
    """Three truths x 20 seeds, one run of each chirp: per parameter at least 90 % of the
    95 % intervals hold the truth, and the mean error is below a third of the half-width."""
    rows = coverage_study(SPEC, TRUTHS, 20)
    for c in rows:
        if c.name in PHYSICAL:
            assert c.coverage >= 0.9, c
            assert abs(c.bias_ratio) < 1 / 3, c
