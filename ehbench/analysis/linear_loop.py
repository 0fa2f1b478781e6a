"""The closed loop of a linear controller (PID, LSFI) on the Jacobian linearisation of the
plant, as python-control sees it: the peer reference for the measured frequency response.

The plant is :func:`ehbench.control.linearise.jacobian` of the controller's model (the
linearisation LSFI is designed on) at the operating point of the sine's mean force, states
(x_p, v_p, p_b, p_t), output the pressure force F = A_b p_b - A_t p_t. What the sampled rig
adds to it, each modelled rather than tolerated (``docs/metrics.md``, cross-check):

- the rig's second-order spool lag (``rig.valve.f_n``, ``zeta``) between the commanded
  current and the flow law's input, when ``rig.valve.spool_dynamics`` is on;
- sampling: the command is held over a sample (zero-order hold): the plant is discretised
  with ``control.sample_system(..., method="zoh")`` at the loop's ``sim.Ts``;
- the computation delay ``sim.delay`` (0 or 1 sample; a fractional delay is refused);
- the controllers exactly as they run (``ehbench.control.pid``, ``.lsfi``): the PID's
  forward-Euler integral and backward-Euler filtered derivative; for LSFI the 30 Hz
  first-order LVDT filter, its backward-difference velocity and the forward-Euler integral.

Left out (they have no slope at the operating point, or none in the model): the valve's
lap and port asymmetry beyond the model's single Cv, Coulomb friction, specimen hysteresis,
sensor noise and quantisation. The closed loop F_d[k] -> F[k] is a discrete state-space
system; :func:`closed_loop_response` evaluates it with ``control.frequency_response``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ehbench.control.linearise import jacobian, operating_point

LINEAR_KINDS = ("pid", "lsfi")
DF_POINTS = 256  #: samples of one period in a describing-function integral [-]
DF_ITERATIONS = 4  #: fixed-point iterations of the amplitudes (converged to 1e-4) [-]


def _control() -> Any:
    try:
        import control  # noqa: PLC0415
    except ImportError:
        raise ImportError(
            "the linear cross-check needs python-control (pip install 'ehbench[dev]')"
        ) from None
    return control


def _describing_gain(fn: Any, bias: float, amp: float) -> float:
    """First-harmonic gain of y = fn(bias + amp sin theta) - fn(bias) [y per unit of amp]."""
    th = (np.arange(DF_POINTS) + 0.5) * (2.0 * np.pi / DF_POINTS)
    y = fn(bias + amp * np.sin(th))
    return float(2.0 * np.mean(y * np.sin(th)) / amp)


def friction_damping(rig: Any, V: float) -> float:
    """Equivalent viscous damping [N s/m] of the rig's Coulomb/Stribeck friction (without its
    viscous part) for a velocity sine of amplitude V [m/s] about rest: its describing
    function (``ehbench.rig.model.friction_force``)."""
    fr = rig.friction

    def coulomb(v: np.ndarray) -> np.ndarray:
        level = fr.F_c + (fr.F_s - fr.F_c) * np.exp(-((v / fr.v_s) ** 2))
        return level * np.tanh(v / fr.v_eps)

    if V <= 0.0:  # the slope at rest
        return float((fr.F_s) / fr.v_eps)
    return _describing_gain(coulomb, 0.0, V)


def flow_gain_factor(drop_on: float, drop_off: float, i_op: float, amp: float) -> float:
    """Describing-function factor on the one-sided flow gain dq/di for a current sine
    i_op + amp sin about the operating current: the law's slope is sqrt(drop_on) for i > 0
    and sqrt(drop_off) for i < 0 (the other pair of ports opens), so a sine that crosses zero
    sees a mean of the two [-]."""
    if amp <= 0.0:
        return 1.0

    def flow(i: np.ndarray) -> np.ndarray:
        return np.where(i >= 0.0, np.sqrt(drop_on) * i, np.sqrt(drop_off) * i)

    return _describing_gain(flow, i_op, amp) / math.sqrt(drop_on)


def plant_ss(
    case: Any, F_op: float, c_extra: float = 0.0, flow_factor: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous (A, B, C) of the linearised plant with the rig's spool lag, from the net
    current [A] to the outputs (x_p [m], p_b [Pa], p_t [Pa], F [N], v_p [m/s]).
    ``c_extra`` [N s/m] adds damping on the piston (friction), ``flow_factor`` multiplies
    the flow gains dq/di (:func:`flow_gain_factor`)."""
    model = case.controller.model
    A4, B4 = jacobian(model, operating_point(model, F_op))
    A4 = A4.copy()
    A4[1, 1] -= c_extra / model.m_p
    B4 = B4 * flow_factor
    valve = case.rig.valve
    C4 = np.zeros((5, 4))
    C4[0, 0], C4[1, 2], C4[2, 3], C4[4, 1] = 1.0, 1.0, 1.0, 1.0
    C4[3, 2], C4[3, 3] = model.A_b, -model.A_t
    if not valve.spool_dynamics:
        return A4, B4.reshape(4, 1), C4
    wn, z = 2.0 * math.pi * valve.f_n, valve.zeta
    A = np.zeros((6, 6))
    A[:4, :4] = A4
    A[:4, 4] = B4  # the flow law's input is the spool position x_v [A equiv.]
    A[4, 5] = 1.0
    A[5, 4], A[5, 5] = -wn * wn, -2.0 * z * wn
    B = np.zeros((6, 1))
    B[5, 0] = wn * wn
    C = np.hstack([C4, np.zeros((5, 2))])
    return A, B, C


def _zoh(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (the matrix exponential of [[A, B], [0, 0]] Ts), as
    ``control.sample_system(..., method="zoh")`` computes it (checked in the tests)."""
    import scipy.linalg  # noqa: PLC0415

    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * Ts)
    return E[:n, :n], E[:n, n:]


def _discrete_plant(
    case: Any, F_op: float, c_extra: float, flow_factor: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A, B, C = plant_ss(case, F_op, c_extra, flow_factor)
    Ad, Bd = _zoh(A, B, case.sim.Ts)
    delay = case.sim.delay
    if delay not in (0.0, 1.0):
        raise ValueError(f"sim.delay: {delay!r}: the linear loop models 0 or 1 sample only")
    if delay == 1.0:  # one more state: the command of the previous sample
        n = Ad.shape[0]
        A1 = np.zeros((n + 1, n + 1))
        A1[:n, :n], A1[:n, n:] = Ad, Bd
        B1 = np.zeros((n + 1, 1))
        B1[n, 0] = 1.0
        Ad, Bd, C = A1, B1, np.hstack([C, np.zeros((C.shape[0], 1))])
    return Ad, Bd, C


def _pid_ss(p: Any, Ts: float) -> tuple[np.ndarray, ...]:
    """(Ac, Bc, Cc, Dc) of the PID from the error e[k] to the current u[k]: states
    (I[k], D[k-1], e[k-1])."""
    a = p.tau_d / (p.tau_d + Ts)
    b = p.Kd / (p.tau_d + Ts)
    # I[k+1] = I + Ki Ts e; D[k] = a D[k-1] + b (e - e[k-1]); u = Kp e + I + D[k]
    Ac = np.array([[1.0, 0.0, 0.0], [0.0, a, -b], [0.0, 0.0, 0.0]])
    Bc = np.array([[p.Ki * Ts], [b], [1.0]])
    Cc = np.array([[1.0, a, -b]])
    Dc = np.array([[p.Kp + b]])
    return Ac, Bc, Cc, Dc


def closed_loop(
    case: Any, F_op: float, c_extra: float = 0.0, flow_factor: float = 1.0, K: Any = None
) -> Any:
    """The discrete closed loop F_d[k] -> (F[k], v_p[k], u[k]) (a ``control.StateSpace``
    with dt = Ts; F the first output); ``c_extra`` and ``flow_factor`` as in `plant_ss`."""
    mats = closed_loop_matrices(case, F_op, c_extra, flow_factor, K)
    return _control().ss(*mats, case.sim.Ts)


def lsfi_gains(case: Any) -> np.ndarray:
    """The LSFI's applied gains for the case (its design on the controller's model)."""
    from ehbench.control import DesignContext  # noqa: PLC0415
    from ehbench.control.lsfi import design  # noqa: PLC0415

    return design(case.controller, DesignContext(reference=case.reference, Ts=case.sim.Ts))[1]


def closed_loop_matrices(
    case: Any, F_op: float, c_extra: float = 0.0, flow_factor: float = 1.0, K: Any = None
) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of :func:`closed_loop`."""
    Ap, Bp, Cp = _discrete_plant(case, F_op, c_extra, flow_factor)
    n, Ts = Ap.shape[0], case.sim.Ts
    cF, cx, cb, ct_ = Cp[3], Cp[0], Cp[1], Cp[2]
    if case.controller_kind == "pid":
        Ac, Bc, Cc, Dc = _pid_ss(case.controller, Ts)
        # e = F_d - F; u = Cc xc + Dc e
        A = np.block([[Ap - Bp @ Dc @ cF[None, :], Bp @ Cc], [-Bc @ cF[None, :], Ac]])
        B = np.vstack([Bp @ Dc, Bc])
        Cu = np.hstack([-Dc @ cF[None, :], Cc])
        Du = Dc
    elif case.controller_kind == "lsfi":
        K = lsfi_gains(case) if K is None else K
        al = math.exp(-2.0 * math.pi * case.rig.sensors.f_lvdt * Ts)
        if not case.rig.sensors.lvdt_filter:
            al = 0.0
        m = case.controller.model
        # controller states (xf[k-1], z[k]); xf = al xf_prev + (1 - al) x_p; v = (xf - xf_prev)/Ts
        # u = -(K0 xf + K1 v + K2 p_b + K3 p_t + K4 z); z' = z + Ts (A_b p_b - A_t p_t - F_d)
        kx = K[0] * (1 - al) + K[1] * (1 - al) / Ts  # on x_p
        kf = K[0] * al + K[1] * (al - 1) / Ts  # on xf_prev
        Ky = kx * cx + K[2] * cb + K[3] * ct_  # on the plant state
        A = np.zeros((n + 2, n + 2))
        A[:n, :n] = Ap - Bp @ Ky[None, :]
        A[:n, n] = -Bp[:, 0] * kf
        A[:n, n + 1] = -Bp[:, 0] * K[4]
        A[n, :n] = (1 - al) * cx
        A[n, n] = al
        A[n + 1, :n] = Ts * (m.A_b * cb - m.A_t * ct_)
        A[n + 1, n + 1] = 1.0
        B = np.zeros((n + 2, 1))
        B[n + 1, 0] = -Ts
        Cu = np.zeros((1, n + 2))
        Cu[0, :n], Cu[0, n], Cu[0, n + 1] = -Ky, -kf, -K[4]
        Du = np.zeros((1, 1))
    else:
        raise ValueError(f"controller.kind: {case.controller_kind!r} is not one of {LINEAR_KINDS}")
    C = np.zeros((3, A.shape[0]))
    C[0, :n], C[1, :n], C[2] = cF, Cp[4], Cu[0]
    D = np.zeros((3, 1))
    D[2, 0] = Du[0, 0]
    return A, B, C, D


def _response(mats: tuple[np.ndarray, ...], f: float, Ts: float) -> np.ndarray:
    """C (z I - A)^-1 B + D at z = exp(j 2 pi f Ts): (F, v_p, u) per unit F_d."""
    A, B, C, D = mats
    z = np.exp(2j * np.pi * f * Ts)
    return (C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D).ravel()


def quasi_linear(
    case: Any, F_op: float, f: float, amplitude: float | None, iterations: int = DF_ITERATIONS
) -> tuple[complex, float, float]:
    """The closed-loop F/F_d at f [Hz], with the friction damping and the flow-gain factor
    of the describing functions at the velocity and current amplitudes of that response
    (fixed-point iteration from the Jacobian's own values); (H, c_extra, flow_factor).
    ``amplitude`` None: the plain Jacobian loop (no friction, one-sided flow gain)."""
    c_extra, factor, Ts = 0.0, 1.0, case.sim.Ts
    K = lsfi_gains(case) if case.controller_kind == "lsfi" else None
    H = _response(closed_loop_matrices(case, F_op, K=K), f, Ts)
    if amplitude is not None:
        m = case.controller.model
        op = operating_point(m, F_op)
        drop_on, drop_off = (
            (m.p_S - op.p_b, op.p_b - m.p_R) if op.branch > 0 else (op.p_b - m.p_R, m.p_S - op.p_b)
        )
        for _ in range(iterations):
            c_extra = friction_damping(case.rig, amplitude * abs(H[1]))
            factor = flow_gain_factor(drop_on, drop_off, op.i, amplitude * abs(H[2]))
            H = _response(closed_loop_matrices(case, F_op, c_extra, factor, K), f, Ts)
    # the result of record: python-control's frequency_response of the final loop
    resp = _control().frequency_response(
        closed_loop(case, F_op, c_extra, factor, K), [2.0 * np.pi * f]
    )
    return complex(np.asarray(resp.complex).reshape(-1)[0]), c_extra, factor


def closed_loop_response(
    case: Any, F_op: float, freqs: np.ndarray, amplitude: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude [dB] and phase lag [deg, positive behind, unwrapped from the lowest
    frequency] of the linear closed loop at ``freqs`` [Hz], by ``control.frequency_response``;
    with ``amplitude`` [N], the quasi-linear loop of :func:`quasi_linear` at that amplitude."""
    if amplitude is None:  # one loop for all frequencies
        resp = _control().frequency_response(
            closed_loop(case, F_op), 2.0 * np.pi * np.asarray(freqs, dtype=float)
        )
        H = np.asarray(resp.complex)[0].reshape(-1)
    else:
        H = np.array([quasi_linear(case, F_op, float(f), amplitude)[0] for f in freqs])
    lag = -np.degrees(np.unwrap(np.angle(H)))
    return 20.0 * np.log10(np.abs(H)), lag
