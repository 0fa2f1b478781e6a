"""Sensors as the controller sees them: pressure transducers and a filtered LVDT.

Pressures get seeded Gaussian noise and quantisation; the LVDT position gets noise and
quantisation, then a first-order low-pass at ``f_lvdt`` discretised exactly for a held input
(a = exp(-2 pi f_lvdt Ts)), and the velocity is its backward difference. The filter state
starts at the initial position, so a run starts without a sensor transient.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ehbench.rig.model import X_PB, X_PT, X_VP, X_XP, X_Z, specimen_force
from ehbench.rig.params import Sensors
from ehbench.rig.signals import Y_FL, Y_PB, Y_PT, Y_V, Y_X

(S_PNOISE, S_PQUANT, S_XNOISE, S_XQUANT, S_ALPHA, S_FILTER, S_TRUEV, S_FNOISE) = range(8)
# measurement memory: filtered position, previous filtered position
(IO_XF, IO_XF_PREV) = range(2)
N_IO = 2


def pack_sensors(s: Sensors, Ts: float) -> np.ndarray:
    """Sensor parameter vector for sample time Ts [s]."""
    alpha = math.exp(-2.0 * math.pi * s.f_lvdt * Ts)
    return np.array(
        [s.p_noise, s.p_quant, s.x_noise, s.x_quant, alpha, float(s.lvdt_filter),
         float(s.true_velocity), s.F_noise],
        dtype=np.float64,
    )  # fmt: skip


@njit(cache=True, inline="always")
def _quantise(v: float, q: float) -> float:
    return q * math.floor(v / q + 0.5) if q > 0.0 else v


@njit(cache=True, inline="always")
def _noisy(v: float, sd: float, q: float) -> float:
    if sd > 0.0:
        v += sd * np.random.standard_normal()
    return _quantise(v, q)


def initial_io(x0: np.ndarray) -> np.ndarray:
    io = np.empty(N_IO)
    io[IO_XF] = x0[X_XP]
    io[IO_XF_PREV] = x0[X_XP]
    return io


@njit(cache=True, inline="always")
def measure(
    x: np.ndarray, sens: np.ndarray, p: np.ndarray, io: np.ndarray, Ts: float, y: np.ndarray
) -> None:
    """Fill the measured part of y from the true state x; advance the LVDT filter in io."""
    y[Y_PB] = _noisy(x[X_PB], sens[S_PNOISE], sens[S_PQUANT])
    y[Y_PT] = _noisy(x[X_PT], sens[S_PNOISE], sens[S_PQUANT])
    xm = _noisy(x[X_XP], sens[S_XNOISE], sens[S_XQUANT])
    io[IO_XF_PREV] = io[IO_XF]
    if sens[S_FILTER] > 0.5:
        a = sens[S_ALPHA]
        io[IO_XF] = a * io[IO_XF] + (1.0 - a) * xm
    else:
        io[IO_XF] = xm
    y[Y_X] = io[IO_XF]
    if sens[S_TRUEV] > 0.5:
        y[Y_V] = x[X_VP]
    else:
        y[Y_V] = (io[IO_XF] - io[IO_XF_PREV]) / Ts
    f_l = specimen_force(x[X_XP], x[X_VP], x[X_Z], p)
    y[Y_FL] = _noisy(f_l, sens[S_FNOISE], 0.0)
