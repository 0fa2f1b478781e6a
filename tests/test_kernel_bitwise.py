"""The compiled RK4 interval is plain RK4 with the bristle split rule, bit for bit.

``ehbench.rig.model.rk4_interval`` skips the split check below a safe speed (and for the
tanh model) and writes the RK4 stages out inline; these are speed measures that must not
change a bit. Here it is compared with the rule written plainly in Python: every substep
evaluates ``split = ceil(h sigma0 |v| / g(v) / BRISTLE_STEP_LIMIT)`` and takes ``split``
RK4 steps of ``h / split`` (one of h if split <= 1), each stage through the compiled
``rhs``. Python floats and the compiled loop (no fastmath) do the same IEEE operations, so
the states must be equal, not close. The states straddle the safe speed and the split
threshold; a negative control checks that the splitting states really split.

A last-bit change of a trajectory passes the smoke regression (its tolerances are 1e-6
relative, ``docs/regression.md``); ``test_nominal_trajectory_bits`` pins the nominal run's
bytes so that such a change is seen (on Linux x86-64, where the kernels are bitwise
reproducible across CPUs).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import platform

import numpy as np
import pytest

from ehbench.rig import model as m

H = 1e-4  # the nominal substep [s]: Ts 1 ms, 10 substeps


def _plain_interval(
    x: np.ndarray, i_in: float, p: np.ndarray, dt: float, n: int, split: bool = True
) -> np.ndarray:
    """The split rule (none with ``split=False``) and RK4 in Python, each stage through the
    compiled rhs."""
    x = x.copy()
    h = dt / n
    k = [np.empty_like(x) for _ in range(4)]
    for _ in range(n):
        parts = 1
        if split and p[m.P_FMODEL] > 0.5:
            g = m.stribeck_level(x[m.X_VP], p)
            bound = p[m.P_SIG0] * abs(x[m.X_VP]) / g if g > 0.0 else 0.0
            parts = math.ceil(h * bound / m.BRISTLE_STEP_LIMIT)
        hs, steps = (h / parts, parts) if parts > 1 else (h, 1)
        for _ in range(steps):
            m.rhs(x, i_in, p, k[0])
            m.rhs(x + 0.5 * hs * k[0], i_in, p, k[1])
            m.rhs(x + 0.5 * hs * k[1], i_in, p, k[2])
            m.rhs(x + hs * k[2], i_in, p, k[3])
            x = x + hs / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])
    return x


def _compiled_interval(x: np.ndarray, i_in: float, p: np.ndarray, dt: float, n: int):
    x = x.copy()
    m.rk4_interval(x, i_in, p, dt, n, np.empty((5, x.size)))
    return x


def _rig(nominal_case, **friction):
    rig = nominal_case.rig
    return dataclasses.replace(rig, friction=dataclasses.replace(rig.friction, **friction))


def _states(rig, p: np.ndarray) -> list[np.ndarray]:
    """Equilibrium states moving at speeds about the safe speed and the split threshold."""
    x0 = m.equilibrium_state(rig, 3000.0)
    f = rig.friction
    gmin = min(f.F_c, f.F_s)
    v_safe = 0.5 * gmin / (H * f.sigma0)
    v_split = gmin / (H * f.sigma0)  # about where h sigma0 |v| / g(v) reaches 1
    speeds = [0.0, 1e-6, v_safe * (1 - 1e-12), v_safe, v_safe * (1 + 1e-12), 0.999 * v_split,
              1.001 * v_split, 1.5 * v_split, 5.0 * v_split, 2e-3, 0.05]  # fmt: skip
    out = []
    for v in speeds:
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[m.X_VP] = sign * v
            x[m.X_ZF] = 0.3 * sign * gmin / f.sigma0
            out.append(x)
    return out


@pytest.mark.parametrize(
    "friction",
    [{}, {"sigma0": 1e8}, {"sigma0": 1e7, "F_s": 20.0}, {"F_s": 30.0}, {"model": "tanh"}],
    ids=["preset", "sigma0-1e8", "Fs<Fc", "Fs=Fc", "tanh"],
)
def test_rk4_interval_is_plain_rk4_with_the_split_rule(nominal_case, friction):
    rig = _rig(nominal_case, **friction)
    p = m.pack_rig(rig)
    for x in _states(rig, p):
        for i_in, dt, n in ((0.0, 1e-3, 10), (0.01, 1e-3, 10), (-0.02, 5e-4, 3)):
            got = _compiled_interval(x, i_in, p, dt, n)
            want = _plain_interval(x, i_in, p, dt, n)
            assert got.tobytes() == want.tobytes(), (friction, x[m.X_VP], i_in, dt, n)


def test_the_fast_states_split(nominal_case):
    """Negative control: at sigma0 1e8 N/m the states just above the split threshold take
    the split branch, and skipping it there changes the bits (so a skipped split, e.g. a
    safe speed set too high, is seen by the comparison above)."""
    rig = _rig(nominal_case, sigma0=1e8)
    p = m.pack_rig(rig)
    states = _states(rig, p)
    for x in (states[12], states[13], states[14]):  # +1.001 and -1.001, +1.5 x threshold
        g = m.stribeck_level(x[m.X_VP], p)
        assert math.ceil(H * p[m.P_SIG0] * abs(x[m.X_VP]) / g) > 1
        split = _compiled_interval(x, 0.0, p, H, 1)
        assert split.tobytes() == _plain_interval(x, 0.0, p, H, 1).tobytes()
        assert split.tobytes() != _plain_interval(x, 0.0, p, H, 1, split=False).tobytes()


#: sha256 of ``simulate(nominal).data.tobytes()``: the 1001 x 16 float64 trajectory of
#: experiments/nominal.yaml. A change of the model, sensors, controller or integrator that
#: moves any bit changes it: if that change is meant, say so in the commit and set the new
#: value (``python -c "import hashlib; from ehbench import load_spec, simulate; print(hashlib
#: .sha256(simulate(load_spec('experiments/nominal.yaml').base).data.tobytes()).hexdigest())"``).
NOMINAL_SHA256 = "9b518229d2878088ad9428acdea28f2abba4ade2adb7b3ef9df6f2cbd1f3a104"


@pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine() != "x86_64",
    reason="the pinned bits are those of Linux x86-64 (glibc libm)",
)
def test_nominal_trajectory_bits(nominal_run):
    traj, _ = nominal_run
    assert traj.ok and traj.data.shape == (1001, 16)
    assert hashlib.sha256(traj.data.tobytes()).hexdigest() == NOMINAL_SHA256


@pytest.mark.parametrize("noise", ["p_noise", "x_noise", "F_noise"])
def test_the_kernel_seed_is_the_case_seed_when_a_sensor_is_noisy(nominal_case, noise):
    """simulate skips the run id's hash for the seed when no sensor draws noise; any one
    noisy sensor gets the case's seed (a wrong seed would change the noisy runs' bits)."""
    from ehbench.sim.simulate import _kernel_seed

    s = nominal_case.rig.sensors
    assert s.p_noise == s.x_noise == s.F_noise == 0.0
    assert _kernel_seed(nominal_case) == 0
    rig = dataclasses.replace(nominal_case.rig, sensors=dataclasses.replace(s, **{noise: 1e-6}))
    noisy = dataclasses.replace(nominal_case, rig=rig)
    assert _kernel_seed(noisy) == noisy.noise_seed() != 0
