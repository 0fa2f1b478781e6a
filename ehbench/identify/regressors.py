"""From a closed-loop run to the least-squares rows of Eqs (44)-(45), derived from (1)-(3),
(11)-(12) (the printed signs of the D2 and D4 terms are slips, docs/identification.md):

    bottom: [-(V_b + A_b x) dp_b/dt,  D1, -D2, p_t - p_b] . [1/beta_b, Cv1, Cv2, C_Lb] = A_b dx/dt
    top:    [ (V_t - A_t x) dp_t/dt,  D3, -D4, p_t - p_b] . [1/beta_t, Cv3, Cv4, C_Lt] = A_t dx/dt

One row per hold interval [t_k, t_k+1) of the 1 kHz current: the interval mean of Eqs
(1)-(2). The differences (dp/dt, dx/dt) are exact interval means; the level columns are
interval means of the sampled functions (:func:`interval_mean`, :func:`port_mean`). Every
column then goes through the same linear filters (the LVDT filter if the position is the
filtered one, a zero-phase Butterworth), which keeps the linear relation exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.signal import butter, lfilter, sosfiltfilt, ss2tf

from ehbench.identify.schema import Analysis, Known
from ehbench.sim.case import Case

Spool = tuple[np.ndarray, np.ndarray, np.ndarray]  # x_v at interval start, end, mean [A]


@dataclass(frozen=True, eq=False)
class Record:
    """What the lab records at each sample (SI): time, valve current, the two measured
    chamber pressures, the measured supply and return pressures at the valve ports and the
    position (raw or 30 Hz-filtered LVDT); ``t_start`` is the start of the sweep [s]."""

    label: str
    Ts: float
    t_start: float
    t: np.ndarray
    i: np.ndarray
    p_b: np.ndarray
    p_t: np.ndarray
    p_S: np.ndarray
    p_R: np.ndarray
    x: np.ndarray


def _sensor(v: np.ndarray, sd: float, q: float, rng: np.random.Generator) -> np.ndarray:
    """The rig's sensor model (ehbench.rig.sensors): Gaussian noise, then quantisation."""
    out = v + sd * rng.standard_normal(v.shape) if sd > 0 else v.copy()
    return q * np.floor(out / q + 0.5) if q > 0 else out


def record(traj: Any, case: Case, analysis: Analysis) -> Record:
    """The recorded signals of one run. The four pressures the lab records (chambers, and
    supply and return at the valve ports) are drawn from the rig's sensor model (the run's
    channels are the true ones), seeded by the case; the current is the applied one; the
    position is the kernel's filtered LVDT ``x_m`` (the controller's own signal) or the raw
    LVDT samples behind it (the same noise, the digital filter inverted)."""
    if not traj.ok:
        raise RuntimeError(f"{case.label}: the experiment failed ({traj.status})")
    s = case.rig.sensors
    rng = np.random.default_rng([case.noise_seed(), 7])
    p_b, p_t, p_s, p_r = (_sensor(traj[k], s.p_noise, s.p_quant, rng)
                          for k in ("p_b", "p_t", "p_Sv", "p_Rv"))  # fmt: skip
    x = traj["x_m"].copy()
    if analysis.position_signal == "raw" and s.lvdt_filter:  # the samples behind the filter
        x = lvdt_inverse(x, math.exp(-2.0 * math.pi * s.f_lvdt * case.sim.Ts))
    return Record(case.label, case.sim.Ts, case.reference.t0, traj["t"].copy(),
                  traj["i"].copy(), p_b, p_t, p_s, p_r, x)  # fmt: skip


# --- the spool --------------------------------------------------------------------------


@lru_cache(maxsize=64)
def _spool_filters(Ts: float, f_n: float, zeta: float) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Transfer functions from the held current to x_v at the start and at the end of an
    interval and to its mean over it, of the exact (ZOH) discretisation."""
    w = 2.0 * math.pi * f_n
    m = np.zeros((4, 4))
    m[0, 1], m[1, 0], m[1, 1], m[1, 3], m[2, 0] = 1.0, -w * w, -2 * zeta * w, w * w, 1.0
    e = expm(m * Ts)  # states x_v, x_v', int x_v dt; input held
    a2, b2 = e[:2, :2], e[:2, 3:4]
    outputs = ((np.array([[1.0, 0.0]]), 0.0), (a2[:1], b2[0, 0]),
               (e[2:3, :2] / Ts, e[2, 3] / Ts))  # fmt: skip
    filters = []
    for c, d in outputs:
        num, den = ss2tf(a2, b2, c, [[d]])
        filters.append((num[0], den))
    return tuple(filters)


def spool_response(i: np.ndarray, Ts: float, f_n: float, zeta: float) -> Spool:
    """A second-order spool x_v'' = w^2 (i - x_v) - 2 zeta w x_v' driven by the held
    current, exactly (ZOH), from rest: x_v at the start and the end of each hold interval
    and its mean over it [A equiv.]."""
    start, end, mean = (lfilter(num, den, i[:-1]) for num, den in _spool_filters(Ts, f_n, zeta))
    return start, end, mean


def held(i: np.ndarray) -> Spool:
    """The spool taken as the held current itself (x_v = i, the paper's assumption)."""
    return i[:-1], i[:-1], i[:-1]


def spool_of(rec: Record, analysis: Analysis, f_n: float, zeta: float) -> Spool:
    """The spool positions the regression uses: the held current (``spool: none``) or the
    response of a spool of (f_n [Hz], zeta)."""
    if analysis.spool == "none":
        return held(rec.i)
    return spool_response(rec.i, rec.Ts, f_n, zeta)


def _sg(v: np.ndarray) -> np.ndarray:
    return np.where(v > 0.0, v, 0.0)


def _ssqrt(v: np.ndarray) -> np.ndarray:
    return np.sign(v) * np.sqrt(np.abs(v))


def opening(xv: Spool) -> np.ndarray:
    """Interval mean of sg(x_v): exact where x_v keeps its sign; where it crosses zero,
    (sg(x0)^2 + sg(x1)^2) / (2 |x1 - x0|) for x_v linear over the interval."""
    x0, x1, mean = xv
    cross = x0 * x1 < 0
    span = np.where(cross, np.abs(x1 - x0), 1.0)
    return np.where(cross, (_sg(x0) ** 2 + _sg(x1) ** 2) / (2 * span), _sg(mean))


def interval_mean(f: np.ndarray) -> np.ndarray:
    """Mean of a sampled smooth signal over each interval [t_k, t_k+1): the four-point rule
    (-f[k-1] + 13 f[k] + 13 f[k+1] - f[k+2]) / 24, exact for cubics (the trapezoid at the
    two end intervals). The trapezoid alone scales a component at w by 1 - (w Ts)^2 / 12
    against the exact interval means of the difference columns."""
    out = (f[1:] + f[:-1]) / 2
    out[1:-1] = (13.0 * (f[1:-2] + f[2:-1]) - f[:-3] - f[3:]) / 24.0
    return out


def port_mean(xv: Spool, op: np.ndarray, f_mean: np.ndarray, f_step: np.ndarray) -> np.ndarray:
    """Interval mean of sg(x_v) f for a smooth f with interval mean ``f_mean`` and change
    ``f_step``: the opening ``op`` (:func:`opening`) times f_mean, plus dx_v df / 12 where
    the port stays open (two quantities varying linearly over the interval)."""
    x0, x1, _ = xv
    return op * f_mean + np.where((x0 > 0) & (x1 > 0), (x1 - x0) * f_step / 12.0, 0.0)


# --- filters ----------------------------------------------------------------------------


def lvdt_a(known: Known, Ts: float) -> float:
    """Pole of the discrete LVDT filter x_m[k] = a x_m[k-1] + (1 - a) x[k]."""
    return math.exp(-2.0 * math.pi * known.f_lvdt * Ts)


def lvdt_inverse(xm: np.ndarray, a: float) -> np.ndarray:
    """The LVDT samples x[k] = (x_m[k] - a x_m[k-1]) / (1 - a) behind the filtered ones
    (x_m[-1] taken as x_m[0], the filter at rest)."""
    prev = np.concatenate([xm[:1], xm[:-1]])
    return (xm - a * prev) / (1.0 - a)


def lvdt_filter(z: np.ndarray, a: float) -> np.ndarray:
    """The LVDT's filter along axis 0, started at rest (steady state of the first row)."""
    zi = a * np.atleast_2d(z[0])  # the state of y = x at rest (direct form II transposed)
    return lfilter([1.0 - a], [1.0, -a], z, axis=0, zi=zi)[0]


@lru_cache(maxsize=16)
def _butter(order: int, cutoff: float, fs: float) -> np.ndarray:
    return butter(order, cutoff, fs=fs, output="sos")


def smooth(z: np.ndarray, Ts: float, analysis: Analysis) -> np.ndarray:
    """The zero-phase Butterworth (forward and backward) along axis 0."""
    return sosfiltfilt(_butter(analysis.order, analysis.cutoff, 1.0 / Ts), z, axis=0)


def column_filter(z: np.ndarray, Ts: float, known: Known, analysis: Analysis) -> np.ndarray:
    """What every regressor column goes through: the LVDT filter (only with the filtered
    position, whose target has been through it already), then :func:`smooth`."""
    if analysis.position_signal == "filtered":
        z = lvdt_filter(z, lvdt_a(known, Ts))
    return smooth(z, Ts, analysis)


# --- pressure noise ---------------------------------------------------------------------


def noise_gains(Ts: float, known: Known, analysis: Analysis) -> tuple[float, float]:
    """Variance gains of :func:`column_filter` for white sample noise of unit variance, in
    a difference column (n[k+1] - n[k]) / Ts [1/s^2] and in a level column (its
    :func:`interval_mean`) [-], from the impulse responses."""
    n = max(4001, int(40.0 / (analysis.cutoff * Ts)) | 1)
    e = np.zeros(n)
    e[n // 2] = 1.0
    h = column_filter(np.column_stack([np.diff(e) / Ts, interval_mean(e)]), Ts, known, analysis)
    return float(h[:, 0] @ h[:, 0]), float(h[:, 1] @ h[:, 1])


def _difference_variance(series: list[np.ndarray], order: int) -> tuple[float, float]:
    """White-noise variance [Pa^2] from the ``order``-th differences of sampled signals,
    mean(d^2) / C(2 order, order), and the variance of that estimate [Pa^4]: the squared
    differences are correlated over ``order`` lags exactly (white noise), so their long-run
    variance is the sum of the autocovariances up to that lag, series independent."""
    norm = float(math.comb(2 * order, order))
    z = [np.diff(s, order) ** 2 / norm for s in series]
    n = sum(len(v) for v in z)
    var = float(sum(v.sum() for v in z) / n)
    lrv = 0.0
    for v in z:
        c = v - var
        lrv += float(c @ c) + 2.0 * sum(float(c[lag:] @ c[:-lag]) for lag in range(1, order + 1))
    return var, lrv / n**2


def _transducers(rec: Record, ports: bool) -> list[np.ndarray]:
    return [rec.p_b, rec.p_t, rec.p_S, rec.p_R] if ports else [rec.p_b, rec.p_t]


def record_noise(records: list[Record], ports: bool = True) -> tuple[float, float]:
    """Pressure noise variance [Pa^2] and the variance of that estimate [Pa^4] from the
    whole records: fourth differences suppress a signal at w by (w Ts)^8 (a 12 Hz sweep of
    1 MPa leaves 1e-3 of the noise variance on a chamber), every transducer (``ports``: the
    supply and return ones too) of every record pooled."""
    return _difference_variance([p for r in records for p in _transducers(r, ports)], 4)


def hold_noise(records: list[Record]) -> tuple[float, float]:
    """Pressure noise variance [Pa^2] and its estimate's variance [Pa^4] from the holds
    before the sweeps only (their second halves, the piston still): second differences,
    the chamber transducers of every record pooled (``analysis.noise_from: hold``; ~3 %
    uncertain with 12 records of 0.5 s holds against ~0.5 % from the whole records)."""
    series = []
    for rec in records:
        w = (rec.t >= rec.t_start / 2) & (rec.t < rec.t_start)
        if np.count_nonzero(w) < 20:
            raise ValueError("experiment.settle: the hold is too short to measure the noise")
        series += [rec.p_b[w], rec.p_t[w]]
    return _difference_variance(series, 2)


def _noise_cov(var: float, gains: tuple[float, float], volume: np.ndarray) -> np.ndarray:
    """Pressure-noise covariance of one row: the dp/dt column (times the chamber volume)
    and the leakage column (two transducers). Cross terms vanish (a difference and an
    interval mean of one white noise through one filter are uncorrelated); the noise of
    the orifice columns, (sigma / 2 dp)^2 ~ 1e-6 relative, is left out."""
    r = np.zeros((4, 4))
    r[0, 0] = var * gains[0] * float(np.mean(volume**2))
    r[3, 3] = 2.0 * var * gains[1]
    return r


# --- the rows ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Regression:
    """Filtered, windowed rows of one chamber: Phi [n, 4], target y [n] [m^3/s], times t
    [s], and the pressure-noise covariance of one row of Phi (zero: no correction)."""

    phi: np.ndarray
    y: np.ndarray
    t: np.ndarray
    noise: np.ndarray


@dataclass(frozen=True, eq=False)
class Prepared:
    """The parts of one record that do not depend on the spool model: the window, the
    interval means and changes of the sgn-sqrt port pressure drops of Eqs (46)-(49)
    [Pa^0.5] (``roots``: [n, 4] each), the filtered dp/dt
    columns of both chambers and the leakage column, the filtered targets, the noise
    covariance of those columns, and what the orifice columns' noise needs: the pressure
    noise variance [Pa^2], the level-column gain and whether supply and return are
    measured (their transducers add noise to the orifice columns)."""

    rec: Record
    keep: np.ndarray
    t: np.ndarray
    roots: tuple[np.ndarray, np.ndarray]
    static: np.ndarray
    y: np.ndarray
    noise: tuple[np.ndarray, np.ndarray]
    var: float
    level_gain: float
    port_sensors: bool


def prepare(rec: Record, known: Known, analysis: Analysis, var: float) -> Prepared:
    """Window, spool-independent columns and noise (pressure noise variance ``var`` [Pa^2],
    0: no bias correction) of one record. The chamber volumes take
    the position behind the LVDT filter (:func:`lvdt_inverse`) when it is the filtered one;
    supply and return are the measured port pressures or the known constants
    (``analysis.supply``); the window runs from the sweep start to ``trim`` before the end."""
    k, pb, pt = known, rec.p_b, rec.p_t
    ps, pr = (rec.p_S, rec.p_R) if analysis.supply == "measured" else (k.p_S, k.p_R)
    x = lvdt_inverse(rec.x, lvdt_a(k, rec.Ts)) if analysis.position_signal == "filtered" \
        else rec.x  # fmt: skip
    xm = (x[1:] + x[:-1]) / 2  # the volume factor: midpoint is second order
    dpb, dpt, dx = (np.diff(v) / rec.Ts for v in (pb, pt, rec.x))
    vol_b, vol_t = k.V_b + k.A_b * xm, k.V_t - k.A_t * xm
    cols = np.column_stack([-vol_b * dpb, vol_t * dpt, interval_mean(pt - pb)])
    t = rec.t[:-1] + rec.Ts / 2
    keep = (t >= rec.t_start) & (t <= t[-1] - analysis.trim)
    static = column_filter(cols, rec.Ts, k, analysis)[keep]
    y = smooth(np.column_stack([k.A_b * dx, k.A_t * dx]), rec.Ts, analysis)[keep]
    roots = np.column_stack([_ssqrt(ps - pb), _ssqrt(pb - pr), _ssqrt(pt - pr),
                             _ssqrt(ps - pt)])  # fmt: skip
    gains = noise_gains(rec.Ts, k, analysis)
    noise = (_noise_cov(var, gains, vol_b[keep]), _noise_cov(var, gains, vol_t[keep]))
    root_means = np.column_stack([interval_mean(r) for r in roots.T])
    return Prepared(rec, keep, t[keep], (root_means, np.diff(roots, axis=0)), static, y,
                    noise, var, gains[1],
                    analysis.supply == "measured")  # fmt: skip


def orifice_noise(prep: Prepared, ops: tuple[np.ndarray, ...], printed_signs: bool = False
                  ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Noise covariance the orifice columns add to the rows of both chambers. A column
    op sqrt(dp) carries op n / (2 sqrt(dp)) of each transducer in dp; the chamber's own
    transducer also sits in the leakage column, hence the cross terms (each + mean(w) var
    g, w = op / (2 sqrt(dp))). Slowly varying factors are averaged over the window."""
    g = prep.var * prep.level_gain
    w = [(op / (2.0 * np.maximum(np.abs(prep.roots[0][:, j]), 1.0)))[prep.keep]
         for j, op in enumerate(ops)]  # fmt: skip
    both = 2.0 if prep.port_sensors else 1.0
    out = []
    for a, b in ((0, 1), (2, 3)):  # the two orifice columns of each chamber
        r = np.zeros((4, 4))
        r[1, 1], r[2, 2] = both * g * np.mean(w[a] ** 2), both * g * np.mean(w[b] ** 2)
        r[1, 3] = r[3, 1] = g * np.mean(w[a])
        r[2, 3] = r[3, 2] = (-1.0 if printed_signs else 1.0) * g * np.mean(w[b])
        out.append(r)
    return out[0], out[1]


def regressions(prep: Prepared, xv: Spool, known: Known, analysis: Analysis,
                printed_signs: bool = False) -> tuple[Regression, Regression]:  # fmt: skip
    """Both chambers' regressions of one prepared record for spool positions ``xv``.
    ``printed_signs`` takes +D2 and +D4 as Eqs (44)-(45) print them (a slip)."""
    neg = (-xv[0], -xv[1], -xv[2])
    on, off = opening(xv), opening(neg)
    ops, spools = (on, off, on, off), (xv, neg, xv, neg)
    mean, step = prep.roots
    d = np.column_stack([port_mean(spools[j], ops[j], mean[:, j], step[:, j])
                         for j in range(4)])  # fmt: skip
    d = column_filter(d, prep.rec.Ts, known, analysis)[prep.keep]
    s = 1.0 if printed_signs else -1.0
    st = prep.static
    phi_b = np.column_stack([st[:, 0], d[:, 0], s * d[:, 1], st[:, 2]])
    phi_t = np.column_stack([st[:, 1], d[:, 2], s * d[:, 3], st[:, 2]])
    nb, nt = orifice_noise(prep, ops, printed_signs) if prep.var > 0 else (0.0, 0.0)
    return (Regression(phi_b, prep.y[:, 0], prep.t, prep.noise[0] + nb),
            Regression(phi_t, prep.y[:, 1], prep.t, prep.noise[1] + nt))  # fmt: skip
