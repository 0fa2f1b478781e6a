"""Parameters of the simulated rig (the truth), in SI units.

Every field carries its unit in brackets and its bounds in the field metadata (see
:func:`ehbench.core.fields.fld`). The presets live in :mod:`ehbench.rig.presets`, where each
value is labelled *stated*, *derived* or *typical* with its reason (``docs/rig-notes.md``).

Symbols follow the paper's nomenclature (``docs/nomenclature.md``). The spool position is
expressed in *current-equivalent* units [A]: ``x_v = i`` in steady state, so the valve
coefficients ``Cv_i = G_v K_v,i`` of Eq (13) apply to the spool position directly and the lap
lengths ``u_i`` are given in [A] of equivalent current.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ehbench.core.fields import check_bounds, fld

CV_UNIT = "m^3/(s*A*Pa^0.5)"


@dataclass(frozen=True)
class Actuator:
    """Double-ended piston actuator and its chambers, Eqs (1)-(3), (7)-(9)."""

    A_b: float = fld(
        4.83e-4,
        "m^2",
        "piston area, bottom chamber",
        lo=0.0,
        lo_open=True,
        plausible=(5e-5, 5e-3),
        shown="cm^2",
    )
    A_t: float = fld(
        4.83e-4,
        "m^2",
        "piston area, top chamber",
        lo=0.0,
        lo_open=True,
        plausible=(5e-5, 5e-3),
        shown="cm^2",
    )
    V_b: float = fld(
        4.0e-5,
        "m^3",
        "bottom chamber oil volume at x_p = 0",
        lo=0.0,
        lo_open=True,
        plausible=(5e-6, 1e-3),
        shown="cm^3",
    )
    V_t: float = fld(
        4.0e-5,
        "m^3",
        "top chamber oil volume at x_p = 0",
        lo=0.0,
        lo_open=True,
        plausible=(5e-6, 1e-3),
        shown="cm^3",
    )
    stroke: float = fld(
        0.102,
        "m",
        "full stroke; end stops at +-stroke/2",
        lo=0.0,
        lo_open=True,
        plausible=(0.01, 1.0),
        shown="mm",
    )
    m_p: float = fld(
        10.0,
        "kg",
        "moving mass: piston, rod, fixture, oil",
        lo=0.0,
        lo_open=True,
        plausible=(0.5, 500.0),
        shown="kg",
    )
    beta_e: float = fld(
        850e6,
        "Pa",
        "effective bulk modulus",
        lo=0.0,
        lo_open=True,
        plausible=(1e8, 5e9),
        shown="MPa",
    )
    C_L: float = fld(
        5e-13,
        "m^3/(s*Pa)",
        "internal (cross-piston) laminar leakage, Eq (3)",
        plausible=(-1e-11, 1e-11),
        shown="cm^3/(s*MPa)",
    )
    C_Le: float = fld(
        0.0,
        "m^3/(s*Pa)",
        "external leakage of each chamber to drain",
        lo=0.0,
        plausible=(0.0, 1e-11),
        shown="cm^3/(s*MPa)",
    )
    g: float = fld(
        9.80665,
        "m/s^2",
        "gravity acting on m_p (0 to switch off)",
        lo=0.0,
        plausible=(0.0, 20.0),
        shown="m/s^2",
    )

    def __post_init__(self) -> None:
        check_bounds(self)
        half = self.stroke / 2
        if self.V_b - self.A_b * half <= 0 or self.V_t - self.A_t * half <= 0:
            raise ValueError("V_b/V_t: chamber volume must stay > 0 over the stroke [m^3]")


@dataclass(frozen=True)
class Valve:
    """Four-way servovalve: orifices (4)-(6) and (11)-(12), spool lag, saturation."""

    Cv1: float = fld(
        2.80e-6,
        CV_UNIT,
        "coefficient, port 1 (supply -> bottom)",
        lo=0.0,
        plausible=(0.0, 5e-5),
        shown="cm^3/(s*mA*MPa^0.5)",
    )
    Cv2: float = fld(
        2.73e-6,
        CV_UNIT,
        "coefficient, port 2 (bottom -> return)",
        lo=0.0,
        plausible=(0.0, 5e-5),
        shown="cm^3/(s*mA*MPa^0.5)",
    )
    Cv3: float = fld(
        2.77e-6,
        CV_UNIT,
        "coefficient, port 3 (top -> return)",
        lo=0.0,
        plausible=(0.0, 5e-5),
        shown="cm^3/(s*mA*MPa^0.5)",
    )
    Cv4: float = fld(
        2.70e-6,
        CV_UNIT,
        "coefficient, port 4 (supply -> top)",
        lo=0.0,
        plausible=(0.0, 5e-5),
        shown="cm^3/(s*mA*MPa^0.5)",
    )
    u1: float = fld(
        0.0,
        "A",
        "lap of port 1 (+ underlap, - overlap), current-equivalent",
        plausible=(-5e-3, 5e-3),
        shown="mA",
    )
    u2: float = fld(
        0.0, "A", "lap of port 2, current-equivalent", plausible=(-5e-3, 5e-3), shown="mA"
    )
    u3: float = fld(
        0.0, "A", "lap of port 3, current-equivalent", plausible=(-5e-3, 5e-3), shown="mA"
    )
    u4: float = fld(
        0.0, "A", "lap of port 4, current-equivalent", plausible=(-5e-3, 5e-3), shown="mA"
    )
    i_rated: float = fld(
        0.05,
        "A",
        "rated current; the input saturates here",
        lo=0.0,
        lo_open=True,
        plausible=(1e-3, 1.0),
        shown="mA",
    )
    i_null: float = fld(
        0.0,
        "A",
        "spool null offset x_v,off, current-equivalent",
        plausible=(-5e-3, 5e-3),
        shown="mA",
    )
    dp_lam: float = fld(
        2e4,
        "Pa",
        "laminar transition of the orifice law (regularisation)",
        lo=0.0,
        lo_open=True,
        plausible=(1.0, 1e6),
        shown="kPa",
    )
    spool_dynamics: bool = fld(True, "", "second-order spool lag on (else x_v = i)")
    f_n: float = fld(
        100.0,
        "Hz",
        "spool natural frequency",
        lo=0.0,
        lo_open=True,
        plausible=(10.0, 1e3),
        shown="Hz",
    )
    zeta: float = fld(0.6, "", "spool damping ratio", lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class Specimen:
    """Specimen reaction F_L on the piston: spring-damper plus optional Dahl hysteresis (rate
    independent; set by its loss factor ``eta`` or its force ``F_hyst``)."""

    K_s: float = fld(5.0e6, "N/m", "specimen stiffness", lo=0.0, plausible=(1e5, 1e9), shown="MN/m")
    c_s: float = fld(
        1000.0, "N*s/m", "specimen damping", lo=0.0, plausible=(0.0, 1e6), shown="N*s/m"
    )
    x_s0: float = fld(
        0.0,
        "m",
        "piston position at which the spring force is zero",
        plausible=(-0.5, 0.5),
        shown="mm",
    )
    F_hyst: float = fld(
        0.0,
        "N",
        "Dahl hysteresis force amplitude (0: off)",
        lo=0.0,
        plausible=(0.0, 2e4),
        shown="N",
    )
    x_hyst: float = fld(
        1e-4,
        "m",
        "Dahl hysteresis characteristic travel",
        lo=0.0,
        lo_open=True,
        plausible=(1e-7, 1e-2),
        shown="mm",
    )
    eta: float = fld(
        0.0,
        "",
        "loss factor of the Dahl hysteresis at a sine of amplitude 2 x_hyst (0: off); sets "
        "F_hyst = pi eta K_s x_hyst / (2 - tanh 2)",
        lo=0.0,
        plausible=(0.0, 0.3),
    )

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.eta > 0.0 and self.F_hyst > 0.0:
            raise ValueError(
                f"eta: {self.eta!r} and F_hyst: {self.F_hyst!r} both set; "
                "give one (eta derives F_hyst)"
            )

    @property
    def F_hyst_eff(self) -> float:
        """The Dahl force amplitude [N] the kernel uses: F_hyst, or the one eta implies."""
        return self.F_hyst if self.eta <= 0.0 else hyst_force(self.eta, self.K_s, self.x_hyst)


#: amplitude (in units of x_hyst) at which Specimen.eta is the loss factor
ETA_AMPLITUDE = 2.0


def dahl_loop_area(F_h: float, x_h: float, X: float) -> float:
    """Area [J] of the steady loop of a Dahl element (dz/dx = (1 - z sgn v) / x_h, force
    F_h z) under a displacement sine of amplitude X: 4 F_h (X - x_h tanh(X / x_h))."""
    return 4.0 * F_h * (X - x_h * math.tanh(X / x_h))


def hyst_force(eta: float, K_s: float, x_h: float) -> float:
    """F_h such that the Dahl loop at X = 2 x_h has the area pi eta K_s X^2 of loss factor eta."""
    X = ETA_AMPLITUDE * x_h
    return math.pi * eta * K_s * X * X / dahl_loop_area(1.0, x_h, X)


#: friction.model values and their kernel codes
FRICTION_MODELS = {"tanh": 0.0, "lugre": 1.0}


@dataclass(frozen=True)
class Friction:
    """Piston seal friction: LuGre (presliding bristles + Stribeck curve, the default) or
    viscous + tanh-smoothed Coulomb with an optional Stribeck bump (``model: tanh``)."""

    model: str = fld("lugre", "", "friction model: 'lugre' (presliding) or 'tanh' (smoothed)")
    F_c: float = fld(30.0, "N", "Coulomb friction", lo=0.0, plausible=(0.0, 2e3), shown="N")
    F_s: float = fld(
        30.0,
        "N",
        "static (breakaway) friction; = F_c: no Stribeck",
        lo=0.0,
        plausible=(0.0, 2e3),
        shown="N",
    )
    v_s: float = fld(
        0.01, "m/s", "Stribeck velocity", lo=0.0, lo_open=True, plausible=(1e-5, 1.0), shown="mm/s"
    )
    v_eps: float = fld(
        1e-3,
        "m/s",
        "Coulomb smoothing velocity (tanh model only)",
        lo=0.0,
        lo_open=True,
        plausible=(1e-6, 0.1),
        shown="mm/s",
    )
    c_v: float = fld(
        300.0,
        "N*s/m",
        "viscous friction coefficient (LuGre sigma2)",
        lo=0.0,
        plausible=(0.0, 1e6),
        shown="N*s/m",
    )
    sigma0: float = fld(
        1e6,
        "N/m",
        "LuGre bristle stiffness (presliding stiffness)",
        lo=0.0,
        lo_open=True,
        plausible=(1e4, 1e8),
        shown="MN/m",
    )
    sigma1: float = fld(
        3162.0,
        "N*s/m",
        "LuGre bristle damping",
        lo=0.0,
        plausible=(0.0, 1e5),
        shown="N*s/m",
    )

    def __post_init__(self) -> None:
        if self.model not in FRICTION_MODELS:
            raise ValueError(f"model: {self.model!r} is not one of {tuple(FRICTION_MODELS)}")
        check_bounds(self)


@dataclass(frozen=True)
class Supply:
    """Supply and return at the valve ports: constant, or lumped hose + accumulator."""

    p_S: float = fld(
        20.7e6,
        "Pa",
        "supply pressure (accumulator/manifold)",
        lo=0.0,
        lo_open=True,
        plausible=(1e6, 5e7),
        shown="MPa",
    )
    p_R: float = fld(
        0.3e6,
        "Pa",
        "return pressure (accumulator/manifold)",
        lo=0.0,
        plausible=(1e4, 5e6),
        shown="MPa",
    )
    lines: bool = fld(False, "", "lumped hose model on (else p_S, p_R at the valve are constant)")
    L_hose: float = fld(
        2.0e7,
        "kg/m^4",
        "hose inertance rho*l/A",
        lo=0.0,
        lo_open=True,
        plausible=(1e5, 1e10),
        shown="kg/m^4",
    )
    R_hose: float = fld(
        1.2e8,
        "Pa*s/m^3",
        "hose laminar resistance",
        lo=0.0,
        plausible=(0.0, 1e11),
        shown="Pa*s/m^3",
    )
    C_hose: float = fld(
        1.3e-12,
        "m^3/Pa",
        "hose + port capacitance V/beta",
        lo=0.0,
        lo_open=True,
        plausible=(1e-15, 1e-9),
        shown="cm^3/MPa",
    )

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.p_R >= self.p_S:
            raise ValueError(f"p_R: {self.p_R!r} is not < p_S = {self.p_S!r} [Pa]")


@dataclass(frozen=True)
class Sensors:
    """Pressure transducers and LVDT as the controller sees them."""

    p_noise: float = fld(
        0.0, "Pa", "pressure noise standard deviation", lo=0.0, plausible=(0.0, 1e6), shown="kPa"
    )
    p_quant: float = fld(
        0.0, "Pa", "pressure quantisation step (0: none)", lo=0.0, plausible=(0.0, 1e6), shown="kPa"
    )
    x_noise: float = fld(
        0.0, "m", "LVDT noise standard deviation", lo=0.0, plausible=(0.0, 1e-3), shown="um"
    )
    x_quant: float = fld(
        0.0, "m", "LVDT quantisation step (0: none)", lo=0.0, plausible=(0.0, 1e-3), shown="um"
    )
    f_lvdt: float = fld(
        30.0,
        "Hz",
        "LVDT first-order low-pass cut-off",
        lo=0.0,
        lo_open=True,
        plausible=(1.0, 1e3),
        shown="Hz",
    )
    lvdt_filter: bool = fld(True, "", "low-pass the LVDT before differentiating")
    true_velocity: bool = fld(False, "", "feed back the true velocity (ideal tests only)")
    F_noise: float = fld(
        0.0, "N", "load-cell noise standard deviation", lo=0.0, plausible=(0.0, 1e3), shown="N"
    )

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class RigParams:
    """The complete rig: what the simulator integrates (the truth)."""

    actuator: Actuator = Actuator()
    valve: Valve = Valve()
    specimen: Specimen = Specimen()
    friction: Friction = Friction()
    supply: Supply = Supply()
    sensors: Sensors = Sensors()
