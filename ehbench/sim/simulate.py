"""The sampled closed loop: sensors -> controller -> ZOH current -> plant, and its Trajectory.

:func:`simulate` is pure (no files, no globals) and is the only place that integrates the
plant. The default path is one compiled call (:func:`closed_loop`) over every sample and RK4
substep. ``integrator='reference'`` runs the same per-sample logic with scipy's ``solve_ivp``
(Radau, tight tolerances) restarted at each sample, for verification.

Per sample k (t_k = k Ts): check the state, record it, measure, compute the command,
apply it after the computation delay (``delay`` in samples, 0 to 1: the previous command holds
over [t_k, t_k + delay Ts), the new one from then to t_k+1; delay 1 is one full sample late).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from ehbench.control import CONTROLLERS, DesignContext
from ehbench.control.dispatch import control_step
from ehbench.core.numba_cache import announce_compile
from ehbench.rig import model as m
from ehbench.rig.sensors import initial_io, measure, pack_sensors
from ehbench.rig.signals import N_SIGNALS, Y_DFD, Y_FD, Y_PB, Y_PT, Y_T, Y_TS, Y_V, Y_X
from ehbench.sim.case import Case
from ehbench.sim.trajectory import (  # noqa: F401  (re-exported: the old home)
    C_F,
    C_FD,
    C_FL,
    C_FM,
    C_I,
    C_ICMD,
    C_PB,
    C_PRV,
    C_PSV,
    C_PT,
    C_T,
    C_VM,
    C_VP,
    C_XM,
    C_XP,
    C_XV,
    CHANNELS,
    N_CH,
    Trajectory,
)

STATUS = {0: "ok", 1: "unstable: non-finite state", 2: "unstable: pressure outside [0, 1.5 p_S]",
          3: "unstable: piston at an end stop"}  # fmt: skip


@njit(cache=True, inline="always")
def _state_status(x: np.ndarray, p: np.ndarray) -> int:
    for j in range(x.shape[0]):
        if not np.isfinite(x[j]):
            return 1
    hi = 1.5 * p[m.P_PS]
    if x[m.X_PB] < 0.0 or x[m.X_PT] < 0.0 or x[m.X_PB] > hi or x[m.X_PT] > hi:
        return 2
    if abs(x[m.X_XP]) >= 0.5 * p[m.P_STROKE]:
        return 3
    return 0


@njit(cache=True)
def sample_io(
    k: int,
    x: np.ndarray,
    p: np.ndarray,
    sens: np.ndarray,
    io: np.ndarray,
    kind: int,
    cp: np.ndarray,
    cs: np.ndarray,
    y: np.ndarray,
    fd: np.ndarray,
    dfd: np.ndarray,
    Ts: float,
    delay: float,
    prev: np.ndarray,
    out: np.ndarray,
) -> int:
    """Record sample k, run sensors and controller; returns the status (0 ok). The current in
    force at t_k is left in ``prev[1]`` (the previous command when delay > 0), the new command
    in ``prev[0]``."""
    status = _state_status(x, p)
    measure(x, sens, p, io, Ts, y)
    y[Y_FD] = fd[k]
    y[Y_DFD] = dfd[k]
    y[Y_T] = k * Ts
    y[Y_TS] = Ts
    i_cmd = control_step(kind, cp, cs, y) if status == 0 else 0.0
    if not np.isfinite(i_cmd):
        status = 1
    prev[1] = prev[0] if delay > 0.0 else i_cmd
    prev[0] = i_cmd
    _record(k, x, p, y, i_cmd, prev[1], out)
    return status


@njit(cache=True, inline="always")
def _record(
    k: int, x: np.ndarray, p: np.ndarray, y: np.ndarray, i_cmd: float, i_app: float, out: np.ndarray
) -> None:
    out[k, C_T] = y[Y_T]
    out[k, C_F] = p[m.P_AB] * x[m.X_PB] - p[m.P_AT] * x[m.X_PT]
    out[k, C_FM] = p[m.P_AB] * y[Y_PB] - p[m.P_AT] * y[Y_PT]
    out[k, C_FD] = y[Y_FD]
    out[k, C_ICMD] = i_cmd
    out[k, C_I] = i_app
    out[k, C_XP] = x[m.X_XP]
    out[k, C_VP] = x[m.X_VP]
    out[k, C_PB] = x[m.X_PB]
    out[k, C_PT] = x[m.X_PT]
    out[k, C_XV] = x[m.X_XV] if p[m.P_SPOOL] > 0.5 else m.saturate(i_app, p[m.P_IRATED])
    lines = p[m.P_LINES] > 0.5
    out[k, C_PSV] = x[m.X_PSV] if lines else p[m.P_PS]
    out[k, C_PRV] = x[m.X_PRV] if lines else p[m.P_PR]
    out[k, C_FL] = m.specimen_force(x[m.X_XP], x[m.X_VP], x[m.X_Z], p)
    out[k, C_XM] = y[Y_X]
    out[k, C_VM] = y[Y_V]


@njit(cache=True)
def _seed(seed: int) -> None:
    np.random.seed(seed)


@njit(cache=True)
def _advance(
    x: np.ndarray,
    prev: np.ndarray,
    p: np.ndarray,
    Ts: float,
    nsub: int,
    delay: float,
    work: np.ndarray,
) -> None:
    """Integrate one sample: prev[1] over the computation delay, then prev[0] (ZOH)."""
    if delay <= 0.0:
        m.rk4_interval(x, prev[0], p, Ts, nsub, work)
    elif delay >= 1.0:
        m.rk4_interval(x, prev[1], p, Ts, nsub, work)
    else:
        n1 = max(1, int(round(nsub * delay)))
        m.rk4_interval(x, prev[1], p, delay * Ts, n1, work)
        m.rk4_interval(x, prev[0], p, (1.0 - delay) * Ts, max(1, nsub - n1), work)


@njit(cache=True)
def closed_loop(
    x: np.ndarray,
    p: np.ndarray,
    sens: np.ndarray,
    io: np.ndarray,
    kind: int,
    cp: np.ndarray,
    cs: np.ndarray,
    fd: np.ndarray,
    dfd: np.ndarray,
    Ts: float,
    nsub: int,
    delay: float,
    seed: int,
    out: np.ndarray,
) -> tuple:
    """The compiled loop over all samples; returns (status, samples recorded)."""
    np.random.seed(seed)
    y = np.zeros(N_SIGNALS)
    prev = np.zeros(2)
    work = np.empty((5, x.shape[0]))
    n = out.shape[0]
    for k in range(n):
        status = sample_io(k, x, p, sens, io, kind, cp, cs, y, fd, dfd, Ts, delay, prev, out)
        if status != 0:
            return status, k + 1
        if k + 1 < n:
            _advance(x, prev, p, Ts, nsub, delay, work)
    return 0, n


@njit(cache=True)
def _rhs_array(x: np.ndarray, i_app: float, p: np.ndarray) -> np.ndarray:
    dx = np.empty_like(x)
    m.rhs(x, i_app, p, dx)
    return dx


def _reference_loop(x, p, sens, io, kind, cp, cs, fd, dfd, Ts, case: Case, seed, out):
    """The same loop with solve_ivp (Radau) restarted at every sample."""
    from scipy.integrate import solve_ivp  # noqa: PLC0415 (verification only: keep imports light)

    _seed(seed)
    y, prev = np.zeros(N_SIGNALS), np.zeros(2)
    atol = case.sim.atol_scale * _state_scale(case)
    for k in range(out.shape[0]):
        status = sample_io(k, x, p, sens, io, kind, cp, cs, y, fd, dfd, Ts, case.sim.delay,
                           prev, out)  # fmt: skip
        if status != 0:
            return status, k + 1
        if k + 1 < out.shape[0]:
            for i_seg, dt in _segments(prev, Ts, case.sim.delay):
                sol = solve_ivp(lambda _t, s, u=i_seg: _rhs_array(s, u, p), (0.0, dt), x,
                                method="Radau", rtol=case.sim.rtol, atol=atol)  # fmt: skip
                x[:] = sol.y[:, -1]
    return 0, out.shape[0]


def _segments(prev: np.ndarray, Ts: float, delay: float) -> list[tuple[float, float]]:
    """(current, duration) pieces of one sample, as :func:`_advance` integrates them."""
    if delay <= 0.0:
        return [(prev[0], Ts)]
    if delay >= 1.0:
        return [(prev[1], Ts)]
    return [(prev[1], delay * Ts), (prev[0], (1.0 - delay) * Ts)]


def _state_scale(case: Case) -> np.ndarray:
    s = np.ones(m.N_STATE)
    a, v = case.rig.actuator, case.rig.valve
    s[m.X_XP] = a.stroke
    s[m.X_PB] = s[m.X_PT] = s[m.X_PSV] = s[m.X_PRV] = case.rig.supply.p_S
    s[m.X_XV] = v.i_rated
    s[m.X_DXV] = v.i_rated * v.f_n
    s[m.X_QS] = s[m.X_QR] = v.Cv1 * v.i_rated * np.sqrt(case.rig.supply.p_S)
    s[m.X_QB] = s[m.X_QT] = a.A_b * a.stroke
    f = case.rig.friction
    s[m.X_ZF] = max(f.F_c, f.F_s, 1e-3) / f.sigma0  # the bristle deflection in sliding
    return s


def _cache_empty(kernel: Any) -> bool:
    """Whether a cached kernel has nothing compiled for this process to load: not compiled
    here yet and its numba cache index (for the current source hash and file stamp) empty or
    absent. numba's index is read through its cache object; any failure there says False
    (no notice rather than a wrong one)."""
    if kernel.signatures:
        return False
    try:
        return not kernel._cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - numba internals changed: stay silent
        return False


def compile_notice(integrator: str = "rk4") -> None:
    """One line on stderr before the first compile of the simulator in this process
    (:func:`ehbench.core.numba_cache.announce_compile`); nothing if it is cached."""
    if _cache_empty(closed_loop if integrator == "rk4" else _rhs_array):
        announce_compile()


def _kernel_seed(case: Case) -> int:
    """The seed the loop gives the sensors' generator: the case's noise seed when a sensor
    is noisy; 0 otherwise, when nothing is drawn (it saves the run id's hash, ~50 us)."""
    s = case.rig.sensors
    return case.noise_seed() if s.p_noise > 0 or s.x_noise > 0 or s.F_noise > 0 else 0


def simulate(case: Case) -> Trajectory:
    """Run one case and return its Trajectory; an unstable run stops early with its status.
    The first call in a process with an empty kernel cache says so on stderr (about 10 s)."""
    compile_notice(case.sim.integrator)
    entry = CONTROLLERS[case.controller_kind]
    Ts = case.sim.Ts
    n = int(round(case.sim.duration / Ts)) + 1
    t = np.arange(n) * Ts
    fd, dfd = case.reference.evaluate(t)
    ctx = DesignContext(reference=case.reference, Ts=Ts)
    cp = entry.pack(case.controller, ctx)
    cs = entry.initial_state(case.controller, ctx)
    p = m.pack_rig(case.rig)
    x = m.equilibrium_state(case.rig, float(fd[0]))
    sens = pack_sensors(case.rig.sensors, Ts)
    io = initial_io(x)
    out = np.full((n, N_CH), np.nan)
    args = (x, p, sens, io, entry.kind_id, cp, cs, np.ascontiguousarray(fd),
            np.ascontiguousarray(dfd), Ts)  # fmt: skip
    if case.sim.integrator == "rk4":
        code, rows = closed_loop(*args, case.sim.substeps, case.sim.delay, _kernel_seed(case), out)
    else:
        code, rows = _reference_loop(*args, case, _kernel_seed(case), out)
    return Trajectory(out[:rows], STATUS[int(code)], n, tuple(case.reference.steps()))
