"""The step metrics and the verdict's windows, bit for bit as their plain definitions.

``run_metrics`` cuts the arrays once per run, takes windows as slices found by bisection
and shares what several metrics compute (normalised responses, crossings, the steady
window); the verdict takes its windows as slices too. Those are speed measures: here the
metrics are recomputed the plain way (boolean masks from ``window_mask``, each metric by
its own public function on the masked arrays, as ``docs/metrics.md`` defines them) and
must be equal to the last bit, NaN for NaN, on real runs (nominal, noisy, unstable) and
on synthetic records (noise, ties and disorder in t, non-finite tails, windows cut short).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ehbench.reference import Pulse
from ehbench.sim import metrics as M
from ehbench.sim import verdict as V
from ehbench.sim.evaluate import evaluate
from ehbench.sim.verdict import planned_end


def _plain_step(t, F, F_ref, i, x, event, t_end, ss_window=None) -> dict[str, float]:
    """One event's metrics from the public functions on masked arrays."""
    t, F, F_ref, i, x = M._valid(t, F, F_ref, i, x)
    inside = M.window_mask(t, event, t_end)
    if inside is None:
        return dict.fromkeys(M.METRIC_KEYS, M.NAN)
    start, stop = M.window_bounds(event, t_end)
    complete = bool(t[-1] >= stop - 0.5 * float(np.median(np.diff(t))))
    t, F, F_ref, i, x = t[inside], F[inside], F_ref[inside], i[inside], x[inside]
    ss = min(M.SS_FRACTION * (stop - start), M.SS_MAX) if ss_window is None else ss_window
    F_from, F_to, t0 = event.F_from, event.F_to, event.t0
    F_set = M.settled_level_N(t, F, ss)
    tr = t < min(t0 + M.TRANSITION_HALF_WIDTHS * event.half_width, t[-1] - ss)
    exits = M.band_exits(F, F_from, F_to, F_set)
    out = {k: M.lag_s(t, F, F_ref, F_from, F_to, p) for k, p in M.LAG_LEVELS.items()}
    out |= {
        "overshoot_pct": M.overshoot_pct(F, F_from, F_to, F_set),
        "overshoot_target_pct": M.overshoot_target_pct(F, F_from, F_to),
        "undershoot_pct": M.undershoot_pct(F, F_from, F_to),
        "peak_time_s": M.peak_time_s(t, F, F_from, F_to, t0),
        "rise_time_s": M.rise_time_s(t, F, F_from, F_to),
        "ref_rise_time_s": M.rise_time_s(t, F_ref, F_from, F_to),
        "settling_time_s": M.settling_time_s(t, F, F_from, F_to, F_set, t0),
        "steady_state_error_N": M.steady_state_error_N(t, F, F_to, ss),
        "max_error_N": M.max_error_N(F[tr], F_ref[tr]) if tr.any() else M.NAN,
        "iae_transition_Ns": M.iae_Ns(t[tr], F[tr], F_ref[tr]),
        "oscillates": float(exits >= M.OSCILLATION_EXITS),
        "band_exits": exits,
        "peak_current_mA": M.peak_current_mA(i),
        "max_travel_mm": M.max_travel_mm(x),
        "iae_Ns": M.iae_Ns(t, F, F_ref),
        "rms_error_N": M.rms_error_N(F, F_ref),
        "oscillation_count": M.oscillation_count(F, F_from, F_to),
        "chatter_rate_hz": M.chatter_rate_hz(t, i),
    }
    if not complete:
        out = {**dict.fromkeys(M.METRIC_KEYS, M.NAN), "rise_time_s": out["rise_time_s"]}
    return {k: out[k] for k in M.METRIC_KEYS}


def _plain_run(t, F, F_ref, i, x, events, t_end, ss_window=None) -> dict[str, float]:
    out = {}
    for label, suffix in (("apply", ""), ("remove", "_down")):
        ev = next((e for e in events if e.label == label), None)
        m = (
            dict.fromkeys(M.METRIC_KEYS, M.NAN)
            if ev is None
            else _plain_step(t, F, F_ref, i, x, ev, t_end, ss_window)
        )
        out |= {k + suffix: v for k, v in m.items()}
    return out


def _bits(d: dict[str, float]) -> dict[str, bytes]:
    return {k: np.float64(v).tobytes() for k, v in d.items()}


def _assert_same(t, F, F_ref, i, x, events, t_end, ss_window=None) -> None:
    fast = M.run_metrics(t, F, F_ref, i, x, events, t_end=t_end, ss_window=ss_window)
    plain = _plain_run(t, F, F_ref, i, x, events, t_end, ss_window)
    assert list(fast) == list(M.ALL_METRIC_KEYS)
    assert _bits(fast) == _bits(plain)


def _assert_same_parts(t, events, t_end) -> None:
    """The verdict's slices select the samples of event_parts' masks."""
    dt = M.sample_period(t)
    for ev in events:
        parts, cut = V.event_parts(t, ev, t_end), V._event_slices(t, dt, ev, t_end)
        assert (parts is None) == (cut is None)
        if parts is not None:
            for mask, sl in zip(parts, cut, strict=True):
                np.testing.assert_array_equal(np.flatnonzero(mask), np.arange(t.size)[sl])


def _traj_args(traj):
    return (traj["t"], traj["F"], traj["F_d"], traj["i"], traj["x_p"], traj.events,
            planned_end(traj))  # fmt: skip


def test_nominal_run(nominal_run):
    traj, metrics = nominal_run
    args = _traj_args(traj)
    _assert_same(*args)
    _assert_same(*args, ss_window=0.03)
    assert _bits(metrics) == _bits(_plain_run(*args))
    _assert_same_parts(traj["t"], traj.events, planned_end(traj))


def _with(case, **ctl):
    return dataclasses.replace(case, controller=dataclasses.replace(case.controller, **ctl))


@pytest.mark.parametrize("k_o", [2000.0, 20000.0], ids=["ringing", "unstable"])
def test_ringing_and_unstable_runs(nominal_case, k_o):
    traj, _ = evaluate(_with(nominal_case, k_o=k_o))
    assert traj.ok == (k_o < 10000)
    _assert_same(*_traj_args(traj))
    _assert_same_parts(traj["t"], traj.events, planned_end(traj))


REF = Pulse(F0=500.0, F1=3500.0, t_on=0.1, t_off=0.35, T=0.02)
TS = 1e-3


def _synthetic(seed: int, n: int = 501):
    """A noisy lagged response to REF with a decaying ring, current and travel."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * TS
    F_ref, _ = REF.evaluate(t)
    F = np.empty(n)
    F[0] = F_ref[0]
    for k in range(1, n):
        F[k] = F[k - 1] + 0.3 * (F_ref[k - 1] - F[k - 1])
    F += 40.0 * np.exp(-t / 0.05) * np.sin(300.0 * t) + rng.normal(0.0, 5.0, n)
    i = 0.01 * np.tanh((F_ref - F) / 200.0) + rng.normal(0.0, 1e-4, n)
    x = 1e-4 * F / 3000.0
    return t, F, F_ref, i, x


@pytest.mark.parametrize("seed", range(4))
def test_synthetic_records(seed):
    t, F, F_ref, i, x = _synthetic(seed)
    events = REF.steps()
    _assert_same(t, F, F_ref, i, x, events, float(t[-1]))
    _assert_same(t, F, F_ref, i, x, events, float(t[-1]), ss_window=0.01)
    _assert_same(t[:300], F[:300], F_ref[:300], i[:300], x[:300], events, float(t[-1]))
    _assert_same_parts(t, events, float(t[-1]))
    _assert_same_parts(t[:300], events, float(t[-1]))


def test_non_finite_tail_and_short_records():
    t, F, F_ref, i, x = _synthetic(7)
    events = REF.steps()
    F_bad = F.copy()
    F_bad[260:] = np.nan  # a divergence: the data stop inside the remove window
    _assert_same(t, F_bad, F_ref, i, x, events, float(t[-1]))
    for n in (0, 1, 2, 99, 101, 102):  # before, at and just after the apply window starts
        _assert_same(t[:n], F[:n], F_ref[:n], i[:n], x[:n], events, float(t[-1]))
    _assert_same(t, F, F_ref, i, x, events, 100.0)  # t_end beyond the data


def test_ties_and_disorder_in_t():
    """Repeated and shuffled times: the slices where t ascends (ties), masks where not."""
    t, F, F_ref, i, x = _synthetic(3)
    events = REF.steps()
    t_ties = np.round(t, 2)  # ten samples per time
    _assert_same(t_ties, F, F_ref, i, x, events, float(t[-1]))
    _assert_same_parts(t_ties, events, float(t[-1]))
    order = np.random.default_rng(0).permutation(t.size)
    assert not M.ascending_times(t[order])
    _assert_same(t[order], F[order], F_ref[order], i[order], x[order], events, float(t[-1]))


@pytest.mark.parametrize("delta", [0.0, -5e-10, 5e-10, -2e-9, 2e-9])
@pytest.mark.parametrize("end", ["start", "stop"])
def test_window_slice_is_window_mask(end, delta):
    """A sample placed ``delta`` from a window end: within the 1e-6 sample period widening
    of the ends (5e-10 s) and outside it (2e-9 s) it falls on the same side for both."""
    t_end = 0.5
    for ev in REF.steps():
        edge = M.window_bounds(ev, t_end)[0 if end == "start" else 1]
        t = (np.arange(501) - 250) * TS + edge + delta  # sample 250 at the edge + delta
        mask = M.window_mask(t, ev, t_end)
        sl = M.window_slice(t, M.sample_period(t), ev, t_end)
        assert (mask is None) == (sl is None)
        if mask is not None:
            np.testing.assert_array_equal(t[mask], t[sl])
        _, F, F_ref, i, x = _synthetic(5)
        _assert_same(t, F, F_ref, i, x, REF.steps(), t_end)
        _assert_same_parts(t, REF.steps(), t_end)


def test_the_plain_recomputation_can_fail():
    """Negative control: a metric that read its window one sample short is caught."""
    t, F, F_ref, i, x = _synthetic(1)
    events = REF.steps()
    plain = _plain_run(t, F, F_ref, i, x, events, float(t[-1]))
    shifted = M.run_metrics(t[1:], F[:-1], F_ref[:-1], i[:-1], x[:-1], events, float(t[-1]))
    assert _bits(shifted) != _bits(plain)


def test_finite_sample_period_is_the_median_spacing():
    """The median without np.median's wrapping, bit for bit, on odd and even counts of
    uniform, jittered, repeated and scattered times."""
    rng = np.random.default_rng(11)
    for n in [*range(0, 40), 1000, 1001, 4096]:
        for t in (np.arange(n) * 1e-3, np.arange(n) * 1e-3 + rng.normal(0, 1e-7, n),
                  np.round(np.arange(n) * 1e-3, 2), np.sort(rng.uniform(0, 5, n)),
                  rng.normal(0, 1, n)):  # fmt: skip
            want = M.sample_period(t)
            assert np.float64(M.finite_sample_period(t)).tobytes() == np.float64(want).tobytes()
