"""Per-cycle metrics (ehbench.sim.cycles) on synthetic traces of known amplitude, phase,
offset and harmonics: each recovered within a stated tolerance, and negative controls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ehbench.reference import Sine, SineBlocks
from ehbench.sim.cycles import Block, blocks_of, cycle_table, cyclic_summary, settled_response

TS = 1e-3


def _trace(
    f=10.0,
    A=3000.0,
    mean=4000.0,
    ratio=0.95,
    lag_deg=12.0,
    offset_err=25.0,
    h2=0.03,
    h3=0.01,
    duration=2.0,
    t0=0.0,
):
    t = np.arange(int(round(duration / TS)) + 1) * TS
    w = 2 * math.pi * f
    tau = t - t0
    F_d = mean + A * np.sin(w * tau)
    phi = math.radians(lag_deg)
    F = (
        mean
        + offset_err
        + ratio * A * np.sin(w * tau - phi)
        + h2 * ratio * A * np.sin(2 * w * tau + 0.3)
        + h3 * ratio * A * np.sin(3 * w * tau - 1.0)
    )
    return t, F, F_d


@pytest.mark.parametrize("f", [10.0, 7.3, 45.0])  # whole and fractional samples per cycle
def test_recovers_amplitude_phase_offset_harmonics(f):
    t, F, F_d = _trace(f=f)
    blocks = (Block(0.0, f, 4000.0, 3000.0, None),)
    rows = cycle_table(t, F, F_d, blocks)
    assert len(rows) == math.floor(2.0 * f + 1e-9)
    s = cyclic_summary(t, F, F_d, blocks, rows)
    # tolerances: the fit is exact for a sum of the fitted harmonics (rounding only)
    assert s["amplitude_error_pct"] == pytest.approx(-5.0, abs=1e-6)
    assert s["phase_lag_deg"] == pytest.approx(12.0, abs=1e-6)
    assert s["phase_lag_ms"] == pytest.approx(12.0 / 360.0 / f * 1e3, abs=1e-6)
    assert s["mean_error_N"] == pytest.approx(25.0, abs=1e-6)
    assert s["thd_pct"] == pytest.approx(100 * math.hypot(0.03, 0.01), abs=1e-6)
    assert s["cycles_to_settle"] != s["cycles_to_settle"]  # never within 1 %: NaN
    assert s["cycles_to_steady"] == 0.0  # but steady from the first cycle


def test_peaks_valleys_against_sampled_extremes():
    t, F, F_d = _trace(ratio=1.0, lag_deg=0.0, offset_err=40.0, h2=0.0, h3=0.0)
    rows = cycle_table(t, F, F_d, (Block(0.0, 10.0, 4000.0, 3000.0, None),))
    for r in rows:
        assert r["peak_error_N"] == pytest.approx(40.0, abs=1e-6)
        assert r["valley_error_N"] == pytest.approx(40.0, abs=1e-6)
        assert r["peak_error_pct"] == pytest.approx(100 * 40 / 3000, abs=1e-6)


def test_cycles_to_settle_counts_the_transient():
    f, A = 10.0, 3000.0
    t = np.arange(2001) * TS
    F_d = A * np.sin(2 * math.pi * f * t)
    env = 1.0 - 0.2 * np.exp(-t / 0.05)  # amplitude error 20 % decaying with 50 ms
    F = env * F_d
    s = cyclic_summary(t, F, F_d, (Block(0.0, f, 0.0, A, None),))
    # the mean envelope error of cycle k is about 20 exp(-(k + 0.5)/(10 * 0.05)) %: within
    # 1 % from k = 2 (1.6 % at k = 1, 0.6 % at k = 2)
    assert s["cycles_to_settle"] == 2.0
    assert s["cycles_to_steady"] == 2.0  # settles to 0 error: the same count
    assert s["amplitude_error_pct"] == pytest.approx(0.0, abs=0.1)


def test_negative_control_detects_a_wrong_trace():
    """The same metrics on a trace with 2 % more amplitude and 5 deg more lag must differ by
    that: the recovery is not vacuous."""
    t, F, F_d = _trace(ratio=0.97, lag_deg=17.0)
    s = cyclic_summary(t, F, F_d, (Block(0.0, 10.0, 4000.0, 3000.0, None),))
    assert s["amplitude_error_pct"] != pytest.approx(-5.0, abs=0.5)
    assert s["phase_lag_deg"] != pytest.approx(12.0, abs=0.5)


def test_blocks_of_references_and_per_block_rows():
    ref = SineBlocks(
        offset=4000.0, amplitudes=(1000.0, 3000.0, 2000.0), cycles=(5, 5, 5), frequency=10.0
    )
    t = np.arange(1501) * TS
    F_d, _ = ref.evaluate(t)
    blocks = blocks_of("sine_blocks", ref)
    assert [b.amplitude for b in blocks] == [1000.0, 3000.0, 2000.0]
    rows = cycle_table(t, F_d * 0.9 + 0.1 * 4000.0, F_d, blocks)
    assert len(rows) == 15
    assert all(r["amplitude_error_pct"] == pytest.approx(-10.0, abs=1e-6) for r in rows)
    assert [r["settled"] for r in rows[:5]] == [0.0, 1.0, 1.0, 1.0, 1.0]
    sine = blocks_of("sine", Sine(offset=0.0, amplitude=-2.0, frequency=5.0))
    assert sine[0].amplitude == 2.0 and sine[0].n_cycles is None
    assert blocks_of("pulse", object()) == ()


def test_settled_response_one_fit_over_settled_cycles():
    t, F, F_d = _trace(f=31.6, duration=0.3, h2=0.0, h3=0.0)
    r = settled_response(t, F, F_d, Block(0.0, 31.6, 4000.0, 3000.0, None))
    # 0.3 s x 31.6 Hz = 9.5 cycles; the 0.1 s settling window takes 4 (3.16 rounded up)
    assert r["cycles"] == 5
    assert r["amplitude_ratio"] == pytest.approx(0.95, abs=1e-9)
    assert r["phase_lag_deg"] == pytest.approx(12.0, abs=1e-6)
