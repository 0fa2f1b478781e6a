"""Tests of ehbench.reference: analytic derivatives, events, rise time, validation."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from ehbench.reference import (
    REFERENCES,
    Blocks,
    Chirp,
    Pulse,
    Sine,
    SmoothStep,
    StepEvent,
    Tanh,
    rise_time_of_reference,
    transition_half_width,
)

# One instance per registry entry, with kinks (sine/chirp start and end) away from the grid.
SAMPLES = {
    "smooth_step": dict(F0=200.0, F1=3200.0, t0=0.1, T=0.02),
    "tanh": dict(A_F=1500.0, t0=0.1, T=0.02, offset=1700.0),
    "pulse": dict(F0=200.0, F1=3200.0, t_on=0.1, t_off=0.4, T=0.02),
    "sine": dict(offset=1000.0, amplitude=500.0, frequency=5.0, phase=0.3, t0=0.1002),
    "chirp": dict(offset=1000.0, amplitude=500.0, f0=2.0, f1=40.0, t0=0.1002, duration=0.3),
    "blocks": dict(levels=(0.0, 2000.0, 500.0, 3000.0), times=(0.1, 0.25, 0.4), T=0.02),
    "sine_blocks": dict(
        offset=1000.0, amplitudes=(500.0, 1500.0), cycles=(1, 1), frequency=5.0, t0=0.1002
    ),
}

H = 1e-6  # central-difference step [s]
T_GRID = np.linspace(0.0, 0.6, 601) + 0.5e-4  # stays > 4 H away from every kink


def _fd_check(ref, t, rel=1e-6):
    """Analytic dF/dt against a central difference, tolerance rel x max |dF/dt| [N/s].

    The truncation error H^2 F'''/6 and the rounding error eps |F|/H are both far below
    1e-6 of the peak rate for the parameters used here.
    """
    _, dF = ref.evaluate(t)
    fd = (ref.evaluate(t + H)[0] - ref.evaluate(t - H)[0]) / (2 * H)
    scale = max(float(np.max(np.abs(dF))), 1.0)
    np.testing.assert_allclose(dF, fd, rtol=0, atol=rel * scale)


def test_registry_builds_every_sample():
    assert set(REFERENCES) == set(SAMPLES)
    for name, cls in REFERENCES.items():
        ref = cls(**SAMPLES[name])
        F, dF = ref.evaluate(T_GRID)
        assert F.shape == dF.shape == T_GRID.shape
        assert ref.initial_force() == pytest.approx(INITIAL_FORCE[name], rel=1e-12, abs=1e-9)


def _s0(t0: float, T: float = 0.02) -> float:
    """The unit tanh step (1 + tanh((0 - t0)/T))/2 at t = 0 [-]."""
    return 0.5 * (1.0 + math.tanh(-t0 / T))


#: F_d(0) [N] of each sample, written from the formulas of docs/reference.md, not the code.
INITIAL_FORCE = {
    "smooth_step": 200.0 + 3000.0 * _s0(0.1),
    "tanh": 1700.0 + 1500.0 * math.tanh(-0.1 / 0.02),
    "pulse": 200.0 + 3000.0 * (_s0(0.1) - _s0(0.4)),
    "sine": 1000.0 + 500.0 * math.sin(0.3),  # held at offset + amplitude sin(phase) before t0
    "chirp": 1000.0,  # phase 0 before t0
    "blocks": 2000.0 * _s0(0.1) - 1500.0 * _s0(0.25) + 2500.0 * _s0(0.4),
    "sine_blocks": 1000.0,  # the offset before t0
}


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_derivative_matches_central_difference(name):
    _fd_check(REFERENCES[name](**SAMPLES[name]), T_GRID)


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_evaluate_accepts_scalars_and_is_hashable(name):
    ref = REFERENCES[name](**SAMPLES[name])
    F, dF = ref.evaluate(np.float64(0.2))
    assert np.shape(F) == () and np.shape(dF) == ()
    hash(ref)  # frozen: usable as part of a case's content hash


@settings(max_examples=60, deadline=None)
@given(
    F0=st.floats(-1e4, 1e4),
    jump=st.floats(1.0, 1e4) | st.floats(-1e4, -1.0),
    t0=st.floats(0.0, 0.5),
    T=st.floats(1e-3, 0.1),
    gap=st.floats(0.01, 0.5),
)
def test_property_steps(F0, jump, t0, T, gap):
    """Random smooth step, pulse and blocks: analytic derivative, levels far from steps."""
    refs = (
        SmoothStep(F0, F0 + jump, t0, T),
        Pulse(F0, F0 + jump, t0, t0 + gap, T),
        Blocks((F0, F0 + jump, F0 - jump), (t0, t0 + gap), T),
    )
    t = np.linspace(-0.5, 1.5, 401)
    for ref in refs:
        _fd_check(ref, t)
        far = t0 - 20 * T
        assert float(ref.evaluate(np.array([far]))[0][0]) == pytest.approx(F0, abs=1e-6 * abs(jump))
    settled = SmoothStep(F0, F0 + jump, t0, T).evaluate(np.array([t0 + 20 * T]))[0][0]
    assert settled == pytest.approx(F0 + jump, abs=1e-6 * abs(jump))


@settings(max_examples=60, deadline=None)
@given(
    amplitude=st.floats(-1e4, 1e4),
    f0=st.floats(0.1, 50.0),
    f1=st.floats(0.1, 50.0),
    duration=st.floats(0.05, 1.0),
    phase=st.floats(-math.pi, math.pi),
)
def test_property_sine_chirp(amplitude, f0, f1, duration, phase):
    """Random sine and chirp: analytic derivative away from kinks, continuity at kinks."""
    t0 = 0.2
    chirp = Chirp(100.0, amplitude, f0, f1, t0, duration)
    sine = Sine(100.0, amplitude, f0, phase, t0)
    kinks = np.array([t0, t0 + duration])
    t = np.linspace(0.0, 1.5, 307)
    t = t[np.min(np.abs(t[:, None] - kinks[None, :]), axis=1) > 10 * H]
    for ref in (chirp, sine):
        _fd_check(ref, t, rel=1e-5)
        F = ref.evaluate(np.concatenate([kinks - 1e-9, kinks + 1e-9]))[0]
        scale = abs(amplitude) * 2 * math.pi * max(f0, f1) * 1e-8 + 1e-9
        np.testing.assert_allclose(F[:2], F[2:], rtol=0, atol=scale)


def test_chirp_instantaneous_frequency_and_hold():
    ref = Chirp(0.0, 1.0, 2.0, 42.0, 0.1, 0.5)
    # dF/dt at a zero crossing of the phase (cos = +-1) is 2 pi f_inst A
    _, dF = ref.evaluate(np.array([0.1, 0.6 - 1e-12, 0.7]))
    assert dF[0] == pytest.approx(2 * math.pi * 2.0)
    phi_end = 2 * math.pi * (2.0 * 0.5 + 0.5 * 40.0 * 0.5)
    assert abs(dF[1]) == pytest.approx(abs(2 * math.pi * 42.0 * math.cos(phi_end)), rel=1e-6)
    assert dF[2] == 0.0
    assert ref.evaluate(np.array([5.0]))[0][0] == pytest.approx(math.sin(phi_end))
    assert ref.evaluate(np.array([0.0]))[0][0] == 0.0


def test_sine_holds_before_start():
    ref = Sine(10.0, 2.0, 3.0, phase=0.5, t0=0.2)
    F, dF = ref.evaluate(np.array([0.0, 0.1]))
    np.testing.assert_allclose(F, 10.0 + 2.0 * math.sin(0.5))
    np.testing.assert_array_equal(dF, 0.0)


def test_rise_time_of_smooth_step_numerically():
    T = 0.02
    ref = SmoothStep(100.0, 3100.0, 0.3, T)

    def crossing(fraction):
        return brentq(
            lambda t: ref.evaluate(np.array([t]))[0][0] - (100.0 + 3000.0 * fraction),
            0.0,
            1.0,
            xtol=1e-15,
            rtol=1e-15,
        )

    rise = crossing(0.9) - crossing(0.1)
    assert rise == pytest.approx(2 * math.atanh(0.8) * T, rel=1e-6)
    assert rise_time_of_reference(T) == pytest.approx(rise, rel=1e-6)
    assert rise_time_of_reference(0.02) == pytest.approx(0.0439, abs=5e-5)


def test_tanh_is_eq39_literally():
    ref = Tanh(A_F=1000.0, t0=0.1, T=0.02)
    F, _ = ref.evaluate(np.array([0.1, 10.0, -10.0]))
    np.testing.assert_allclose(F, [0.0, 1000.0, -1000.0], atol=1e-9)
    (ev,) = ref.steps()
    assert (ev.F_from, ev.F_to, ev.label, ev.t_next) == (-1000.0, 1000.0, "apply", None)
    (ev,) = Tanh(A_F=1000.0, t0=0.1, T=0.02, offset=500.0).steps()
    assert (ev.F_from, ev.F_to) == (-500.0, 1500.0)
    assert Tanh(1000.0, 0.1, 0.02).initial_force() == pytest.approx(1000 * math.tanh(-5.0))


def test_events():
    hw = transition_half_width(0.02)
    assert SmoothStep(**SAMPLES["smooth_step"]).steps() == (
        StepEvent(0.1, 200.0, 3200.0, "apply", None, hw),
    )
    on, off = Pulse(**SAMPLES["pulse"]).steps()
    assert (on.t0, on.F_from, on.F_to, on.label, on.t_next) == (0.1, 200.0, 3200.0, "apply", 0.4)
    assert (off.t0, off.F_from, off.F_to, off.label, off.t_next) == (
        0.4,
        3200.0,
        200.0,
        "remove",
        None,
    )
    assert (on.direction, off.direction) == ("up", "down")
    blocks = Blocks(**SAMPLES["blocks"]).steps()
    assert [e.label for e in blocks] == ["apply", "remove", "apply"]
    assert [(e.F_from, e.F_to) for e in blocks] == [(0.0, 2000.0), (2000.0, 500.0), (500.0, 3000.0)]
    assert [e.t_next for e in blocks] == [0.25, 0.4, None]
    assert Sine(**SAMPLES["sine"]).steps() == () and Chirp(**SAMPLES["chirp"]).steps() == ()


def test_half_width_bounds_the_transition():
    T = 0.02
    ref = SmoothStep(0.0, 1.0, 0.0, T)
    hw = transition_half_width(T)
    F, _ = ref.evaluate(np.array([-hw, hw]))
    np.testing.assert_allclose(F, [1e-3, 1 - 1e-3], rtol=1e-9)


def test_blocks_accepts_lists():
    ref = Blocks(levels=[0, 1000], times=[0.1], T=0.01)
    assert ref.levels == (0.0, 1000.0) and ref.times == (0.1,)
    assert dataclasses.asdict(ref)["levels"] == (0.0, 1000.0)


BAD = [
    (SmoothStep, dict(F0=0.0, F1=1.0, t0=0.1, T=0.0), "T: 0.0 is not > 0 [s]"),
    (SmoothStep, dict(F0=0.0, F1=1.0, t0=0.1, T=-1.0), "T: -1.0 is not > 0 [s]"),
    (SmoothStep, dict(F0=0.0, F1=0.0, t0=0.1, T=0.02), "F1: 0.0 equals F0"),
    (SmoothStep, dict(F0=float("nan"), F1=1.0, t0=0.1, T=0.02), "F0: nan is not finite [N]"),
    (Tanh, dict(A_F=0.0, t0=0.1, T=0.02), "A_F: 0.0 is not != 0 [N]"),
    (Pulse, dict(F0=0.0, F1=1.0, t_on=0.3, t_off=0.3, T=0.02), "t_off: 0.3 is not > t_on"),
    (Sine, dict(offset=0.0, amplitude=1.0, frequency=0.0), "frequency: 0.0 is not > 0 [Hz]"),
    (Chirp, dict(offset=0.0, amplitude=1.0, f0=1.0, f1=-2.0, t0=0.0, duration=1.0), "f1: -2.0"),
    (Chirp, dict(offset=0.0, amplitude=1.0, f0=1.0, f1=2.0, t0=0.0, duration=0.0), "duration"),
    (Blocks, dict(levels=(0.0, 1.0, 2.0), times=(0.1,), T=0.02), "times: (0.1,) has 1 entries"),
    (Blocks, dict(levels=(0.0, 1.0, 2.0), times=(0.2, 0.1), T=0.02), "times[1]: 0.1 is not >"),
    (Blocks, dict(levels=(0.0,), times=(), T=0.02), "levels: (0.0,) has 1 entries"),
    (Blocks, dict(levels=(0.0, 1.0, 1.0), times=(0.1, 0.2), T=0.02), "levels[2]: 1.0 equals"),
    (Blocks, dict(levels=(0.0, 1.0), times=(0.1,), T=0.0), "T: 0.0 is not > 0 [s]"),
    (StepEvent, dict(t0=0.1, F_from=0.0, F_to=1.0, label="up"), "label: 'up' is not one of"),
    (StepEvent, dict(t0=0.1, F_from=0.0, F_to=1.0, label="apply", t_next=0.1), "t_next: 0.1"),
]


@pytest.mark.parametrize(("cls", "kwargs", "message"), BAD)
def test_bad_values_raise_with_field_name(cls, kwargs, message):
    with pytest.raises(ValueError) as info:
        cls(**kwargs)
    assert message in str(info.value)


def test_rise_time_helper_rejects_bad_T():
    with pytest.raises(ValueError, match=r"T: 0.0 is not > 0 \[s\]"):
        rise_time_of_reference(0.0)
