"""The closed loop of a linear controller (PID, LSFI) on the Jacobian linearisation of the
plant, as python-control sees it: the peer reference for the measured frequency response.

The plant is :func:`ehbench.control.linearise.jacobian` (the linearisation LSFI is designed
on) evaluated on the rig's own values (:func:`rig_model`: the rig's truth, not the
controller's belief; each chamber's row with its own port coefficient) at the operating
point of the sine's mean force, states (x_p, v_p, p_b, p_t), output the pressure force
F = A_b p_b - A_t p_t. That Jacobian holds the specimen as a spring-damper (K_s, c_s) and
the viscous friction c_v; it has neither the LuGre bristle state z_f nor the pad's Dahl
state z of ``ehbench.rig.model``. What the sampled rig adds to it, each modelled rather
than tolerated (``docs/metrics.md``, cross-check):

- the rig's second-order spool lag (``rig.valve.f_n``, ``zeta``) between the commanded
  current and the flow law's input, when ``rig.valve.spool_dynamics`` is on;
- sampling: the command is held over a sample (zero-order hold): the plant is discretised
  with ``control.sample_system(..., method="zoh")`` at the loop's ``sim.Ts``;
- the computation delay ``sim.delay`` (0 or 1 sample; a fractional delay is refused);
- the controllers exactly as they run (``ehbench.control.pid``, ``.lsfi``): the PID's
  forward-Euler integral and backward-Euler filtered derivative; for LSFI the 30 Hz
  first-order LVDT filter, its backward-difference velocity and the forward-Euler integral;
- with an amplitude (:func:`quasi_linear`), describing functions at the amplitudes of the
  response itself: the seal friction by ``rig.friction.model`` (LuGre: the first harmonic
  of its periodic bristle cycle, which at small amplitude is the presliding linearisation
  z_f' = v, a spring sigma0 and a damper sigma1; tanh: the equivalent damping of the
  smoothed Coulomb/Stribeck curve), the pad's Dahl hysteresis (closed-form loop; a spring
  F_hyst / x_hyst at small amplitude) as a stiffness and damping on the piston, and the
  kink of the flow law at zero current.

Left out: the valve's lap, the supply hoses, gravity (no slope), sensor noise and
quantisation, and the harmonics the nonlinearities make. The closed loop F_d[k] -> F[k] is
a discrete state-space system; :func:`closed_loop_response` evaluates it with
``control.frequency_response``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ehbench.control.linearise import jacobian, operating_point
from ehbench.control.model import PlantModel

LINEAR_KINDS = ("pid", "lsfi")
DF_POINTS = 256  #: samples of one period in a describing-function integral [-]
DF_ITERATIONS = 4  #: fixed-point iterations of the amplitudes (converged to 1e-4) [-]
LUGRE_POINTS = 512  #: steps of one period in the LuGre cycle [-]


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
    """Equivalent viscous damping [N s/m] of the tanh model's Coulomb/Stribeck friction
    (without its viscous part) for a velocity sine of amplitude V [m/s] about rest: its
    describing function (``ehbench.rig.model.friction_force``, ``friction.model: tanh``).
    At rest the slope of g(0) tanh(v / v_eps), F_s / v_eps."""
    fr = rig.friction

    def coulomb(v: np.ndarray) -> np.ndarray:
        level = fr.F_c + (fr.F_s - fr.F_c) * np.exp(-((v / fr.v_s) ** 2))
        return level * np.tanh(v / fr.v_eps)

    if V <= 0.0:  # the slope at rest
        return float((fr.F_s) / fr.v_eps)
    return _describing_gain(coulomb, 0.0, V)


def _harmonic(force: np.ndarray, th: np.ndarray, X: float, w: float) -> tuple[float, float]:
    """(k, c) of the first harmonic a sin th + b cos th of ``force`` over one period of
    x = X sin th: F ~ k x + c v with k = a / X, c = b / (X w)."""
    a = 2.0 * float(np.mean(force * np.sin(th)))
    b = 2.0 * float(np.mean(force * np.cos(th)))
    return a / X, b / (X * w)


def lugre_describing(rig: Any, X: float, w: float, n: int = LUGRE_POINTS) -> tuple[float, float]:
    """Equivalent stiffness [N/m] and damping [N s/m] of the LuGre seal friction without
    its viscous part, sigma0 z_f + sigma1 dz_f/dt (``ehbench.rig.model.friction_force``),
    for a piston sine x = X sin(w t) about rest: the first harmonic of its periodic cycle.

    The bristle ODE dz/dt = v - a(v) z, a = sigma0 |v| / g(v), is integrated exactly for
    the velocity of each of n steps held at its midpoint value (an exponential step: stable
    however stiff the bristles are in sliding); the periodic start is the fixed point of
    the cycle's affine map. As X -> 0 (presliding, z ~ x) the result tends to the
    linearisation (sigma0, sigma1); for X far beyond the presliding range F_c / sigma0 to
    Coulomb's (0, 4 F_c / (pi X w))."""
    fr = rig.friction
    if fr.F_c <= 0.0 and fr.F_s <= 0.0:  # no friction (the kernel's rate is 0 then)
        return 0.0, 0.0
    if X <= 0.0:
        return fr.sigma0, fr.sigma1
    h = 2.0 * math.pi / (n * w)
    th = (np.arange(n) + 0.5) * (2.0 * math.pi / n)
    v = X * w * np.cos(th)
    g = fr.F_c + (fr.F_s - fr.F_c) * np.exp(-((v / fr.v_s) ** 2))
    # g -> 0 (F_c = 0, fast): the bristles follow g at once (a -> inf, z -> g / sigma0)
    a = fr.sigma0 * np.abs(v) / np.maximum(g, 1e-12 * max(fr.F_c, fr.F_s))
    ah = a * h
    small = ah < 1e-9
    zss = np.where(small, 0.0, v / np.where(small, 1.0, a))
    e_full, e_half = np.exp(-ah), np.exp(-0.5 * ah)
    inc = np.where(small, v * h, zss * (1.0 - e_full))  # z+ = e z + inc
    inc_h = np.where(small, 0.5 * v * h, zss * (1.0 - e_half))
    # the map over one period z_n = P z_0 + Q; the start of the periodic cycle Q / (1 - P)
    # (P = 1 only for a motion that never moves the bristles)
    z_start = np.empty(n)
    z, P = 0.0, 1.0
    for k in range(n):
        z_start[k] = z
        z = float(e_full[k]) * z + float(inc[k])
        P *= float(e_full[k])
    z0 = z / (1.0 - P) if P < 1.0 - 1e-12 else -X  # no decay: centre the linear z = x
    scale = np.concatenate(([1.0], np.cumprod(e_full)[:-1]))  # effect of z0 at each step
    zs = z_start + scale * z0
    zm = e_half * zs + inc_h  # z at each midpoint
    force = fr.sigma0 * zm + fr.sigma1 * (v - a * zm)
    return _harmonic(force, th, X, w)


def hysteresis_describing(specimen: Any, X: float, w: float) -> tuple[float, float]:
    """Equivalent stiffness [N/m] and damping [N s/m] of the specimen's Dahl element F_h z,
    dz/dx = (1 - z sgn v) / x_h (``ehbench.rig.model.specimen_force``, ``dahl_rate``), for
    x = X sin(w t): the first harmonic of its steady loop, in closed form on each branch
    (rising from x = -X: z = 1 - (1 + z0) exp(-(x + X) / x_h), z0 = tanh(X / x_h)). As
    X -> 0, (F_h / x_h, 0); its loop area pi X^2 w c is 4 F_h (X - x_h tanh(X / x_h))."""
    F_h, x_h = specimen.F_hyst_eff, specimen.x_hyst
    if F_h <= 0.0:
        return 0.0, 0.0
    if X <= 0.0:
        return F_h / x_h, 0.0
    n = DF_POINTS * 4
    th = (np.arange(n) + 0.5) * (2.0 * math.pi / n)
    x = X * np.sin(th)
    z0 = math.tanh(X / x_h)
    rising = np.cos(th) > 0.0
    # rising: from (-X, -z0); falling (the mirror image): from (X, z0)
    z = np.where(
        rising,
        1.0 - (1.0 + z0) * np.exp(-(x + X) / x_h),
        -1.0 + (1.0 + z0) * np.exp(-(X - x) / x_h),
    )
    return _harmonic(F_h * z, th, X, w)


def mechanics_describing(rig: Any, X: float, w: float) -> tuple[float, float]:
    """(k, c) [N/m, N s/m] the rig's seal friction (beyond its viscous c_v) and specimen
    hysteresis add on the piston for x = X sin(w t), by ``rig.friction.model``: LuGre
    (:func:`lugre_describing`) or tanh (:func:`friction_damping` at V = X w), plus the
    Dahl pad (:func:`hysteresis_describing`)."""
    if rig.friction.model == "lugre":
        k, c = lugre_describing(rig, X, w)
    else:
        k, c = 0.0, friction_damping(rig, X * w)
    kh, ch = hysteresis_describing(rig.specimen, X, w)
    return k + kh, c + ch


def flow_gain_factor(drop_on: float, drop_off: float, i_op: float, amp: float) -> float:
    """Describing-function factor on the one-sided flow gain dq/di for a current sine
    i_op + amp sin about the operating current: the law's slope is sqrt(drop_on) for i > 0
    and sqrt(drop_off) for i < 0 (the other pair of ports opens), so a sine that crosses zero
    sees a mean of the two [-]. A port coefficient enters as Cv^2 times its drop."""
    if amp <= 0.0:
        return 1.0

    def flow(i: np.ndarray) -> np.ndarray:
        return np.where(i >= 0.0, np.sqrt(drop_on) * i, np.sqrt(drop_off) * i)

    return _describing_gain(flow, i_op, amp) / math.sqrt(drop_on)


def rig_model(rig: Any, Cv: float) -> PlantModel:
    """The rig's own values as a :class:`PlantModel` (its truth, not the controller's
    belief), with the one valve coefficient ``Cv`` and the viscous friction c_v."""
    a, s = rig.actuator, rig.supply
    return PlantModel(
        beta_e=a.beta_e, Cv=Cv, C_L=a.C_L, p_S=s.p_S, p_R=s.p_R, A_b=a.A_b, A_t=a.A_t,
        V_b=a.V_b, V_t=a.V_t, i_off=rig.valve.i_null, i_rated=rig.valve.i_rated, m_p=a.m_p,
        K_s=rig.specimen.K_s, c_s=rig.specimen.c_s, c_v=rig.friction.c_v, F_c=rig.friction.F_c,
    )  # fmt: skip


def port_coefficients(rig: Any, branch: float) -> tuple[float, float, float, float]:
    """(Cv_b on, Cv_b off, Cv_t on, Cv_t off) of the ports that feed the bottom and drain
    the top on the operating branch (on) and on the other (off)."""
    v = rig.valve
    if branch > 0:  # supply -> bottom (1), top -> return (3)
        return v.Cv1, v.Cv2, v.Cv3, v.Cv4
    return v.Cv2, v.Cv1, v.Cv4, v.Cv3


def plant_ss(
    case: Any,
    F_op: float,
    c_extra: float = 0.0,
    flow_factor: Any = 1.0,
    k_extra: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous (A, B, C) of the linearised rig, from the net current [A] to the outputs
    (x_p [m], p_b [Pa], p_t [Pa], F [N], v_p [m/s]): the Jacobian of
    :func:`ehbench.control.linearise.jacobian` on the rig's values (:func:`rig_model`),
    each chamber row with the coefficient of its own port, and the spool lag.
    ``k_extra`` [N/m] and ``c_extra`` [N s/m] add stiffness and damping on the piston
    (friction, hysteresis), ``flow_factor`` (one, or a pair for bottom and top) multiplies
    the flow gains dq/di (:func:`flow_gain_factor`)."""
    rig = case.rig
    op = operating_point(rig_model(rig, rig.valve.Cv1), F_op)
    cb, _, ct, _ = port_coefficients(rig, op.branch)
    model = rig_model(rig, cb)
    A4, B4 = jacobian(model, operating_point(model, F_op))
    At, Bt = jacobian(rig_model(rig, ct), operating_point(rig_model(rig, ct), F_op))
    A4, B4 = A4.copy(), B4.copy()
    A4[3], B4[3] = At[3], Bt[3]  # the top chamber's row with its port's coefficient
    A4[1, 0] -= k_extra / model.m_p
    A4[1, 1] -= c_extra / model.m_p
    fb, ft = (flow_factor, flow_factor) if np.isscalar(flow_factor) else flow_factor
    B4[2] *= fb
    B4[3] *= ft
    valve = rig.valve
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
    case: Any, F_op: float, c_extra: float, flow_factor: Any, k_extra: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A, B, C = plant_ss(case, F_op, c_extra, flow_factor, k_extra)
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
    case: Any,
    F_op: float,
    c_extra: float = 0.0,
    flow_factor: Any = 1.0,
    K: Any = None,
    k_extra: float = 0.0,
) -> Any:
    """The discrete closed loop F_d[k] -> (F[k], v_p[k], u[k], x_p[k]) (a
    ``control.StateSpace`` with dt = Ts; F the first output); ``c_extra``, ``k_extra`` and
    ``flow_factor`` as in `plant_ss`."""
    mats = closed_loop_matrices(case, F_op, c_extra, flow_factor, K, k_extra)
    return _control().ss(*mats, case.sim.Ts)


def lsfi_gains(case: Any) -> np.ndarray:
    """The LSFI's applied gains for the case (its design on the controller's model)."""
    from ehbench.control import DesignContext  # noqa: PLC0415
    from ehbench.control.lsfi import design  # noqa: PLC0415

    return design(case.controller, DesignContext(reference=case.reference, Ts=case.sim.Ts))[1]


def closed_loop_matrices(
    case: Any,
    F_op: float,
    c_extra: float = 0.0,
    flow_factor: Any = 1.0,
    K: Any = None,
    k_extra: float = 0.0,
) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of :func:`closed_loop`."""
    Ap, Bp, Cp = _discrete_plant(case, F_op, c_extra, flow_factor, k_extra)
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
    C = np.zeros((4, A.shape[0]))
    C[0, :n], C[1, :n], C[2], C[3, :n] = cF, Cp[4], Cu[0], cx
    D = np.zeros((4, 1))
    D[2, 0] = Du[0, 0]
    return A, B, C, D


def _response(mats: tuple[np.ndarray, ...], f: float, Ts: float) -> np.ndarray:
    """C (z I - A)^-1 B + D at z = exp(j 2 pi f Ts): (F, v_p, u) per unit F_d."""
    A, B, C, D = mats
    z = np.exp(2j * np.pi * f * Ts)
    return (C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D).ravel()


def quasi_linear(
    case: Any, F_op: float, f: float, amplitude: float | None, iterations: int = DF_ITERATIONS
) -> tuple[complex, float, Any, float]:
    """The closed-loop F/F_d at f [Hz] with the describing functions at the amplitudes of
    that response (fixed-point iteration from the Jacobian's own values): the friction and
    specimen hysteresis at the piston amplitude (:func:`mechanics_describing`, by the rig's
    friction model) and the flow-gain factors at the current amplitude;
    (H, c_extra, flow_factor, k_extra). ``amplitude`` None: the plain Jacobian loop of the
    rig (spring-damper, no friction or hysteresis, one-sided flow gain)."""
    c_extra, k_extra, factor, Ts = 0.0, 0.0, (1.0, 1.0), case.sim.Ts
    w = 2.0 * math.pi * f
    K = lsfi_gains(case) if case.controller_kind == "lsfi" else None
    H = _response(closed_loop_matrices(case, F_op, K=K), f, Ts)
    if amplitude is not None:
        rig = case.rig
        s = rig.supply
        op = operating_point(rig_model(rig, rig.valve.Cv1), F_op)
        d_on, d_off = (s.p_S - op.p_b, op.p_b - s.p_R)  # bottom; the top's are the same
        if op.branch < 0:
            d_on, d_off = d_off, d_on
        bo, bf, to, tf = port_coefficients(rig, op.branch)
        for _ in range(iterations):
            k_extra, c_extra = mechanics_describing(rig, amplitude * abs(H[3]), w)
            ia = amplitude * abs(H[2])
            factor = (
                flow_gain_factor(bo * bo * d_on, bf * bf * d_off, op.i, ia),
                flow_gain_factor(to * to * d_on, tf * tf * d_off, op.i, ia),
            )
            H = _response(closed_loop_matrices(case, F_op, c_extra, factor, K, k_extra), f, Ts)
    # the result of record: python-control's frequency_response of the final loop
    resp = _control().frequency_response(closed_loop(case, F_op, c_extra, factor, K, k_extra), [w])
    return complex(np.asarray(resp.complex).reshape(-1)[0]), c_extra, factor, k_extra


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
