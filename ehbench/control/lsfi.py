"""Linear state feedback with integral action (LSFI), designed on the Jacobian linearisation.

    i_v = i_op - K (x - x_op) + i_v,off,    x = (x_m, v_m, p_b, p_t, z),
    dz/dt = F_m - F_d,                        F_m = A_b p_b - A_t p_t

fed back from the same measured signals as the NLC: the 30 Hz-filtered LVDT position, its
differentiated velocity and the two chamber pressures. ``i_op`` is the model's operating
current (a feed-forward of the leakage flow at the operating point).

The design happens once per case in :func:`pack`, in continuous time, on the linearised
controller's model (:func:`ehbench.control.linearise.linearise`) at the operating point of
the reference's first step mean force; never on the rig's truth:

- ``design = "poles"``: ``scipy.signal.place_poles`` places four poles given as two pairs
  (``wn[j]``, ``zeta[j]``): ``-zeta wn +- j wn sqrt(1 - zeta^2)`` for zeta < 1, two real
  poles ``-wn (zeta +- sqrt(zeta^2 - 1))`` for zeta >= 1. The fifth mode of the augmented
  model is the one the input can hardly move (the volume-weighted sum pressure
  V_b p_b + V_t p_t: with matched ports the current drives both chambers by equal and
  opposite flows; :func:`~ehbench.control.linearise.least_controllable_mode`); it is kept at
  its open-loop eigenvalue, since moving it would take gains of the order of 1/(its
  controllability), about 1e10 times the others.
- ``design = "lqr"``: ``K = R^-1 B^T P`` with P from ``scipy.linalg.solve_continuous_are``
  for the diagonal state weight ``q_diag`` (SI: 1/m^2, s^2/m^2, 1/Pa^2, 1/Pa^2, 1/(N s)^2)
  and input weight ``r`` [1/A^2].

Both designs run in scaled coordinates (model-derived scales for position, velocity,
pressure, integral and current) for numerical conditioning; eigenvalues do not depend on
the scaling. The integral is frozen on a sample where the output is saturated and the error
would drive it further (clamping anti-windup). ``gain_scale`` multiplies the designed K
(1 by default); the gain-margin check of :mod:`ehbench.tune` runs the loop at 2.

Default poles: ``ehbench tune experiments/comparison.yaml --controller lsfi`` on the
``paper`` rig preset, the fastest dominant pair (omega, 0.7) with the hydraulic pair left at
its open-loop eigenvalues (1222 rad/s, damping 0.059, on the model at 1.5 kN) that meets
zero steady-state error, no sustained oscillation, gain margin 2 and a delay margin of one
sample by simulation: omega = 133.1 rad/s (see ``docs/controllers.md`` and the provenance in
``experiments/comparison.yaml``; ``tests/test_tune.py`` checks that a fresh tune gives them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ehbench.control.linearise import (
    N_X,
    LinearModel,
    least_controllable_mode,
    linearise,
    operating_force,
    operating_point,
)
from ehbench.control.model import (
    M_AB,
    M_AT,
    M_IOFF,
    M_IRATED,
    N_MODEL,
    PlantModel,
    pack_model,
)
from ehbench.core.fields import check_bounds, fld
from ehbench.rig.signals import Y_FD, Y_PB, Y_PT, Y_TS, Y_V, Y_X

DESIGNS = ("poles", "lqr")
N_AUG = 5
# packed parameters after the model head: operating point, then the five gains
C_IOP, C_XOP, C_PBOP, C_PTOP = range(N_MODEL, N_MODEL + 4)
C_K = N_MODEL + 4
N_PACK = C_K + N_AUG
S_Z = 0  # controller state: integral of the force error [N s]
N_STATE = 1


@dataclass(frozen=True)
class LSFIParams:
    """LSFI controller: pole placement (two (wn, zeta) pairs) or LQR on the linearised model."""

    design: str = fld("poles", "", "'poles' (place_poles) or 'lqr' (continuous ARE)")
    wn: tuple[float, ...] = fld((142.03011940212164, 1389.8556026039844), "rad/s", "natural "
                                "frequencies of the two pole pairs: (force/integral pair, "
                                "hydraulic pair)", plausible=(1.0, 1e4), shown="rad/s")  # fmt: skip
    zeta: tuple[float, ...] = fld((0.7, 0.051049642322431074), "", "damping ratios of the "
                                  "two pole pairs")  # fmt: skip
    q_diag: tuple[float, ...] = fld((0.0, 0.0, 0.0, 0.0, 1.0), "", "LQR state weights (SI: "
                                    "1/m^2, s^2/m^2, 1/Pa^2, 1/Pa^2, 1/(N s)^2)")  # fmt: skip
    r: float = fld(
        1.0,
        "1/A^2",
        "LQR input weight",
        lo=0.0,
        lo_open=True,
        plausible=(1e-6, 1e12),
        shown="1/A^2",
    )
    gain_scale: float = fld(1.0, "", "factor on the designed gains K (1: the design; the "
                            "gain-margin check of ehbench.tune runs it at 2)", lo=0.0,
                            lo_open=True)  # fmt: skip
    model: PlantModel = PlantModel()

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.design not in DESIGNS:
            raise ValueError(f"design: {self.design!r} is not one of {', '.join(DESIGNS)}")
        if len(self.wn) != 2 or len(self.zeta) != 2:
            raise ValueError(f"wn: expected two pole pairs (wn and zeta of length 2), got "
                             f"{len(self.wn)} and {len(self.zeta)} values [rad/s]")  # fmt: skip
        if min(self.wn) <= 0 or min(self.zeta) <= 0:
            raise ValueError(f"wn: every wn and zeta must be > 0, got {self.wn}, {self.zeta}")
        if 1.0 in self.zeta:
            raise ValueError("zeta: 1 gives a double pole, which place_poles cannot place "
                             "with a single input; use e.g. 0.99 or 1.01")  # fmt: skip
        if len(self.q_diag) != N_AUG or min(self.q_diag) < 0:
            raise ValueError(f"q_diag: expected {N_AUG} weights >= 0, got {self.q_diag}")


def pair_poles(wn: float, zeta: float) -> list[complex]:
    """The two poles [rad/s] of a second-order pair of natural frequency wn and damping zeta."""
    if zeta < 1.0:
        re, im = -zeta * wn, wn * math.sqrt(1.0 - zeta * zeta)
        return [complex(re, im), complex(re, -im)]
    root = math.sqrt(zeta * zeta - 1.0)
    return [complex(-wn * (zeta - root)), complex(-wn * (zeta + root))]


def design_poles(params: LSFIParams) -> list[complex]:
    """The four designed poles [rad/s] (the fifth, kept mode is added by :func:`gains`)."""
    return [p for w, z in zip(params.wn, params.zeta, strict=True) for p in pair_poles(w, z)]


def scales(model: PlantModel) -> tuple[np.ndarray, float]:
    """Diagonal state scales (x, v, p_b, p_t, z) [SI] and the current scale [A]."""
    m = model
    dp = m.p_S - m.p_R
    k_h = m.beta_e * m.A_b * m.A_b * (1.0 / m.V_b + 1.0 / m.V_t)  # hydraulic stiffness
    w_h = math.sqrt((m.K_s + k_h) / m.m_p)
    x_s = m.A_b * dp / (m.K_s + k_h)
    return np.array([x_s, x_s * w_h, dp, dp, m.A_b * dp / w_h]), m.i_rated


def kept_mode(lm: LinearModel) -> complex:
    """The open-loop eigenvalue the pole-placement design leaves in place [rad/s]."""
    lam, _ = least_controllable_mode(lm.A, lm.B)
    if abs(lam.imag) > 1e-9 * abs(lam) or lam.real >= 0.0:
        raise ValueError(f"wn: the least controllable mode {lam:.4g} is not real and stable; "
                         "use design 'lqr'")  # fmt: skip
    return complex(lam.real)


def _place_keeping(A: np.ndarray, B: np.ndarray, lam: float, poles: list[complex]) -> np.ndarray:
    """Gains [1 x n] placing ``poles`` while the mode at eigenvalue ``lam`` is neither moved
    nor fed back.

    With v, w the right and left eigenvectors of ``lam`` and V_r a basis of the null space
    of w^T, the coordinates x = v xi_s + V_r xi_r make A block diagonal, diag(lam, A_r). The
    gains K = [0, K_r] T^-1 (K v = 0) leave the closed loop block triangular, so its
    eigenvalues are exactly ``lam`` and those of A_r - B_r K_r, which place_poles sets.
    """
    ev, right = np.linalg.eig(A)
    v = np.real(right[:, int(np.argmin(np.abs(ev - lam)))])
    evl, left = np.linalg.eig(A.T)
    w = np.real(left[:, int(np.argmin(np.abs(evl - lam)))])
    import scipy.linalg  # noqa: PLC0415 (design time only: keep worker start-up light)
    from scipy.signal import place_poles  # noqa: PLC0415

    T = np.column_stack([v, scipy.linalg.null_space(w[None, :])])
    Ti = np.linalg.inv(T)
    At, Bt = Ti @ A @ T, Ti @ B
    Kr = place_poles(At[1:, 1:], Bt[1:], poles, maxiter=100, rtol=1e-10).gain_matrix
    return np.hstack([np.zeros((1, 1)), Kr]) @ Ti


def gains(params: LSFIParams, lm: LinearModel) -> np.ndarray:
    """State-feedback gains K [SI, 5] for u = -K x on the augmented linear model."""
    d, u_s = scales(params.model)
    As = lm.A * d[None, :] / d[:, None]
    Bs = lm.B * u_s / d[:, None]
    if params.design == "poles":
        Ks = _place_keeping(As, Bs, kept_mode(lm).real, design_poles(params))
    else:
        Qs = np.diag(np.asarray(params.q_diag) * d * d)
        Rs = np.array([[params.r * u_s * u_s]])
        import scipy.linalg  # noqa: PLC0415 (design time only)

        P = scipy.linalg.solve_continuous_are(As, Bs, Qs, Rs)
        Ks = np.linalg.solve(Rs, Bs.T @ P)
    return (u_s * Ks[0] / d).astype(np.float64)


def design(params: LSFIParams, ctx: object) -> tuple[LinearModel, np.ndarray]:
    """The linear model at the operating point of ``ctx.reference`` and the applied gains
    ``gain_scale K`` (the design poles hold for ``gain_scale = 1``)."""
    lm = design_model(params.model, ctx)
    return lm, params.gain_scale * gains(params, lm)


def design_model(model: PlantModel, ctx: object) -> LinearModel:
    """The augmented linear model the design uses: ``model`` at the operating point of
    ``ctx.reference`` (the mean force of its first step)."""
    return linearise(model, operating_force(ctx.reference))  # type: ignore[attr-defined]


def hydraulic_pair(lm: LinearModel) -> tuple[float, float]:
    """Natural frequency [rad/s] and damping [-] of the open-loop hydraulic pair: the
    complex eigenvalue pair of the plant part (x_p, v_p, p_b, p_t) of ``lm``, i.e. the
    piston mass on the oil column and the specimen."""
    ev = np.linalg.eigvals(lm.A[:N_X, :N_X])
    lam = ev[int(np.argmax(ev.imag))]
    if lam.imag <= 0.0:
        raise ValueError("wn: the linearised plant has no oscillatory (hydraulic) pair")
    wn = float(abs(lam))
    return wn, float(-lam.real / wn)


def pack(params: LSFIParams, ctx: object) -> np.ndarray:
    """Packed vector: model head, operating current and state (x, p_b, p_t), then K."""
    lm, K = design(params, ctx)
    op = lm.op
    head = [*pack_model(params.model), op.i, op.x_p, op.p_b, op.p_t]
    return np.array([*head, *K], dtype=np.float64)


def initial_state(params: LSFIParams, ctx: object) -> np.ndarray:
    """Bumpless start: the integral z(0) [N s] that makes the first command the model's rest
    current when the plant is at the model's rest state for F_d(0) (0 if k_z = 0)."""
    lm, K = design(params, ctx)
    rest = operating_point(params.model, float(ctx.reference.initial_force()))  # type: ignore[attr-defined]
    u_fb = float(K[:N_X] @ (rest.state - lm.op.state))
    z0 = (lm.op.i - u_fb - rest.i) / K[N_X] if K[N_X] != 0.0 else 0.0
    return np.array([z0])


@njit(cache=True)
def step(cp: np.ndarray, cs: np.ndarray, y: np.ndarray) -> float:
    """One sample of the LSFI law: returns the commanded current [A] and advances ``cs``."""
    e = cp[M_AB] * y[Y_PB] - cp[M_AT] * y[Y_PT] - y[Y_FD]
    k = C_K
    u = cp[C_IOP] - (
        cp[k] * (y[Y_X] - cp[C_XOP])
        + cp[k + 1] * y[Y_V]
        + cp[k + 2] * (y[Y_PB] - cp[C_PBOP])
        + cp[k + 3] * (y[Y_PT] - cp[C_PTOP])
        + cp[k + 4] * cs[S_Z]
    )
    lim = cp[M_IRATED]
    u_sat = min(max(u, -lim), lim)
    kz_e = cp[k + 4] * e
    if not ((u > lim and kz_e < 0.0) or (u < -lim and kz_e > 0.0)):
        cs[S_Z] += y[Y_TS] * e
    return u_sat + cp[M_IOFF]
