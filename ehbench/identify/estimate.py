"""Least squares per chamber and record, the spool fit, the joint covariance, the estimates.

Each chamber of each record is solved on its own (the paper's "several estimates ...
averaged"), by bias-compensated least squares: the pressure-noise covariance of the rows
is subtracted from the normal equations, since noise in the dp/dt column shrinks 1/beta
towards zero. With ``spool: fitted`` the spool's (f_n, zeta), shared by all records, are
found by minimising the same bias-compensated criterion (variable projection: for each
(f_n, zeta) the linear parameters are solved exactly). The covariance of everything is
the Newey-West sandwich of the joint problem, so the intervals include the uncertainty
of the fitted spool and of the shared parameters across records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ehbench.identify.regressors import Prepared, Regression, regressions, spool_of
from ehbench.identify.schema import Analysis, Known
from ehbench.rig.params import RigParams

SIDES = (("beta_b", "Cv1", "Cv2", "C_Lb"), ("beta_t", "Cv3", "Cv4", "C_Lt"))
#: Display unit and its size in SI of each kind of estimate.
DISPLAY = {"beta": ("MPa", 1e6), "Cv": ("cm^3/(s*mA*MPa^0.5)", 1e-6),
           "C_L": ("cm^3/(s*MPa)", 1e-12), "f_n": ("Hz", 1.0), "zeta": ("-", 1.0)}  # fmt: skip
_FD_STEP = 1e-4  # relative step of the spool parameters for the Jacobian


@dataclass(frozen=True, eq=False)
class Fit:
    """One chamber of one record: theta = (1/beta, Cv_a, Cv_b, C_L) [SI] and the fit
    residual y - Phi theta [m^3/s] with the target y at times t [s]."""

    theta: np.ndarray
    residual: np.ndarray
    y: np.ndarray
    t: np.ndarray


@dataclass(frozen=True, eq=False)
class ChirpFit:
    """Both chambers of one record."""

    label: str
    bottom: Fit
    top: Fit


def _scale(reg: Regression) -> np.ndarray:
    s = np.sqrt(np.mean(reg.phi**2, axis=0))
    return np.where(s > 0.0, s, 1.0)


def _normal(reg: Regression, s: np.ndarray) -> np.ndarray:
    a = reg.phi / s
    return a.T @ a - len(reg.y) * reg.noise / np.outer(s, s)


def solve(reg: Regression) -> tuple[Fit, float]:
    """Bias-compensated least squares of one chamber (columns scaled: they differ by
    ~1e10): (Phi'Phi - N R) theta = Phi'y. Returns the fit and its criterion
    |y - Phi theta|^2 - N theta' R theta [m^6/s^2]."""
    s = _scale(reg)
    theta = np.linalg.solve(_normal(reg, s), (reg.phi / s).T @ reg.y) / s
    e = reg.y - reg.phi @ theta
    crit = float(e @ e - len(reg.y) * theta @ reg.noise @ theta)
    return Fit(theta, e, reg.y, reg.t), crit


def fit_records(preps: list[Prepared], known: Known, analysis: Analysis, spool: tuple[float, float],
                printed_signs: bool = False) -> tuple[list, list[ChirpFit], float]:  # fmt: skip
    """Regressions and fits of every record for the spool (f_n [Hz], zeta); the summed
    criterion."""
    regs, fits, total = [], [], 0.0
    for prep in preps:
        pair = regressions(prep, spool_of(prep.rec, analysis, *spool), known, analysis,
                           printed_signs)  # fmt: skip
        (fb, cb), (ft, ct) = solve(pair[0]), solve(pair[1])
        regs.append(pair)
        fits.append(ChirpFit(prep.rec.label, fb, ft))
        total += cb + ct
    return regs, fits, total


def spool_of_q(known: Known, q: np.ndarray) -> tuple[float, float]:
    """(f_n [Hz], zeta) from their log-ratios q to the datasheet's (q empty: the datasheet)."""
    if len(q) == 0:
        return known.spool_f_n, known.spool_zeta
    return known.spool_f_n * math.exp(q[0]), known.spool_zeta * math.exp(q[1])


def spool_parameters(analysis: Analysis) -> int:
    """How many spool parameters are fitted: 2 (f_n, zeta) or 0."""
    return 2 if analysis.spool == "fitted" else 0


def fit_spool(preps: list[Prepared], known: Known, analysis: Analysis,
              printed_signs: bool = False) -> np.ndarray:  # fmt: skip
    """Log-ratios q of (f_n, zeta) to the datasheet's minimising the summed criterion:
    L-BFGS-B from the datasheet, within a factor 4 either way (the criterion is smooth in q;
    from 70 Hz / 0.45 or 150 Hz / 0.8 it reaches the same minimum for a 100 Hz / 0.6 spool)."""

    def crit(q: np.ndarray) -> float:
        return fit_records(preps, known, analysis, spool_of_q(known, q), printed_signs)[2]

    c0 = abs(crit(np.zeros(2))) or 1.0
    res = minimize(
        lambda q: crit(q) / c0,
        np.zeros(2),
        method="L-BFGS-B",
        bounds=[(-math.log(4), math.log(4))] * 2,
        options={"ftol": 1e-12},
    )
    return np.asarray(res.x, dtype=float)


def newey_west(g: np.ndarray, lags: int) -> np.ndarray:
    """Long-run covariance sum_k sum_l w_l g_k g_{k-l}' of a score series g [n, P] with
    Bartlett weights w_l = 1 - l / (lags + 1)."""
    s = g.T @ g
    for lag in range(1, min(lags, len(g) - 1) + 1):
        c = g[lag:].T @ g[:-lag]
        s += (1.0 - lag / (lags + 1.0)) * (c + c.T)
    return s


@dataclass(frozen=True, eq=False)
class Joint:
    """The joint solution: spool log-ratios q (empty if not fitted), theta [records, 2, 4]
    [SI] and the covariance of p = (q, theta.ravel()) in those units: ``cov`` everything,
    ``cov_fit`` the sandwich of the residuals alone (without the uncertainty of the
    measured noise variance that the bias correction subtracts)."""

    q: np.ndarray
    theta: np.ndarray
    cov: np.ndarray
    cov_fit: np.ndarray


def _spool_jacobian(prep: Prepared, known: Known, analysis: Analysis, q: np.ndarray,
                    fits: ChirpFit, printed_signs: bool) -> list[np.ndarray]:  # fmt: skip
    """d(Phi theta)/dq of both chambers [n, 2] by central differences, theta held."""
    cols: list[list[np.ndarray]] = [[], []]
    for j in range(len(q)):
        step = np.zeros(len(q))
        step[j] = _FD_STEP
        out = []
        for sign in (1.0, -1.0):
            xv = spool_of(prep.rec, analysis, *spool_of_q(known, q + sign * step))
            out.append(regressions(prep, xv, known, analysis, printed_signs))
        for c, theta in enumerate((fits.bottom.theta, fits.top.theta)):
            cols[c].append((out[0][c].phi @ theta - out[1][c].phi @ theta) / (2 * _FD_STEP))
    return [np.column_stack(c) if c else np.zeros((len(fits.bottom.y), 0)) for c in cols]


def joint_covariance(preps: list[Prepared], regs: list, fits: list[ChirpFit], known: Known,
                     analysis: Analysis, q: np.ndarray, lags: int, var_var: float = 0.0,
                     printed_signs: bool = False) -> Joint:  # fmt: skip
    """Sandwich covariance M^-1 S M^-1 of the joint problem in scaled units: M the
    bias-compensated Gauss-Newton normal matrix, S the Newey-West sum of the per-sample
    scores (records independent, the two chambers of a record together); plus the
    measured noise variance's own uncertainty ``var_var`` [Pa^4] through the bias
    correction, dp/dvar = M^-1 (N R theta / var) (the noise covariance R is linear in the
    variance; independent of the scores to first order)."""
    nq, nr = len(q), len(preps)
    size = nq + 8 * nr
    m, s_total, unscale = np.zeros((size, size)), np.zeros((size, size)), np.ones(size)
    dvar = np.zeros(size)  # d(normal equations' right side)/d var, scaled
    for r, (prep, pair, fit) in enumerate(zip(preps, regs, fits, strict=True)):
        jq = _spool_jacobian(prep, known, analysis, q, fit, printed_signs) if nq else [
            np.zeros((len(pair[0].y), 0))] * 2  # fmt: skip
        g = np.zeros((len(pair[0].y), nq + 8))  # the scores of q and of this record
        for c, (reg, f) in enumerate(zip(pair, (fit.bottom, fit.top), strict=True)):
            sl = slice(nq + 8 * r + 4 * c, nq + 8 * r + 4 * c + 4)
            sc = _scale(reg)
            a, unscale[sl] = reg.phi / sc, 1.0 / sc
            m[sl, sl] = _normal(reg, sc)
            m[:nq, :nq] += jq[c].T @ jq[c]
            m[:nq, sl] = jq[c].T @ a
            m[sl, :nq] = m[:nq, sl].T
            r_s = reg.noise / np.outer(sc, sc)
            g[:, nq + 4 * c : nq + 4 * c + 4] = a * f.residual[:, None] + r_s @ (f.theta * sc)
            if preps[r].var > 0:
                dvar[sl] = len(reg.y) * r_s @ (f.theta * sc) / preps[r].var
            g[:, :nq] += jq[c] * f.residual[:, None]
        idx = np.r_[0:nq, nq + 8 * r : nq + 8 * r + 8]
        s_total[np.ix_(idx, idx)] += newey_west(g, lags)
    inv = np.linalg.inv(m)
    cov = inv @ s_total @ inv * np.outer(unscale, unscale)
    dp = (inv @ dvar) * unscale
    theta = np.array([[f.bottom.theta, f.top.theta] for f in fits])
    return Joint(q, theta, cov + var_var * np.outer(dp, dp), cov)


# --- the estimates ----------------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    """One estimate [SI] with its standard error, the truth and its display kind."""

    name: str
    kind: str
    value: float
    se: float
    truth: float
    se_fit: float = math.nan  # the residual sandwich alone (no noise-variance part)

    def interval(self, z: float) -> tuple[float, float]:
        return self.value - z * self.se, self.value + z * self.se

    @property
    def error_pct(self) -> float:
        ok = math.isfinite(self.truth) and self.truth != 0.0
        return 100.0 * (self.value / self.truth - 1.0) if ok else math.nan


def _row(name: str, kind: str, value: float, grad: np.ndarray, joint: Joint,
         truth: float) -> Row:  # fmt: skip
    def se(cov: np.ndarray) -> float:
        return float(math.sqrt(max(grad @ cov @ grad, 0.0)))

    return Row(name, kind, float(value), se(joint.cov), truth, se(joint.cov_fit))


def estimates(joint: Joint, known: Known, rig: RigParams) -> tuple[Row, ...]:
    """Per-port rows (averaged over the records), the controller's single values (beta_e
    the mean of beta_b and beta_t, Cv of Cv1..4, C_L of C_Lb and C_Lt, as the paper), and
    the fitted spool; standard errors by the delta method on the joint covariance."""
    a, v = rig.actuator, rig.valve
    truth = {"beta_b": a.beta_e, "beta_t": a.beta_e, "Cv1": v.Cv1, "Cv2": v.Cv2,
             "Cv3": v.Cv3, "Cv4": v.Cv4, "C_Lb": a.C_L, "C_Lt": a.C_L}  # fmt: skip
    nq, nr, size = len(joint.q), joint.theta.shape[0], joint.cov.shape[0]
    vals, grads = {}, {}
    for c, names in enumerate(SIDES):
        for j, name in enumerate(names):
            th = joint.theta[:, c, j]
            idx = nq + 8 * np.arange(nr) + 4 * c + j
            grads[name] = np.zeros(size)
            grads[name][idx] = -1.0 / (nr * th**2) if j == 0 else 1.0 / nr
            vals[name] = float(np.mean(1.0 / th if j == 0 else th))
    combined = (
        ("beta_e", "beta", ("beta_b", "beta_t")),
        ("Cv", "Cv", ("Cv1", "Cv2", "Cv3", "Cv4")),
        ("C_L", "C_L", ("C_Lb", "C_Lt")),
    )
    for name, _, parts in combined:
        vals[name] = float(np.mean([vals[p] for p in parts]))
        grads[name] = np.mean([grads[p] for p in parts], axis=0)
        truth[name] = float(np.mean([truth[p] for p in parts]))
    kind = {n: "beta" if n.startswith("beta") else "C_L" if n.startswith("C_L") else "Cv"
            for n in vals}  # fmt: skip
    rows = [_row(n, kind[n], vals[n], grads[n], joint, truth[n]) for n in vals]
    if nq:
        spool = spool_of_q(known, joint.q)
        for j, (name, k, t) in enumerate((("spool_f_n", "f_n", v.f_n),
                                          ("spool_zeta", "zeta", v.zeta))[:nq]):  # fmt: skip
            g = np.zeros(size)
            g[j] = spool[j]
            rows.append(_row(name, k, spool[j], g, joint,
                             t if v.spool_dynamics else math.nan))  # fmt: skip
    return tuple(rows)
