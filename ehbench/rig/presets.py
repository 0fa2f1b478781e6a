"""Rig presets, each value labelled *stated*, *derived* or *typical* with its reason.

``paper`` is the fatigue-testing rig of the paper (``docs/rig-notes.md``): stated values
from the paper, derived values computed from them, typical values inside the ranges of that
class of hardware. ``ideal`` removes every effect the controller neglects; it exists for the
analytic tests (an ideal plant under the NLC follows de/dt = -k_o e).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

from ehbench.rig.params import (
    Actuator,
    Friction,
    RigParams,
    Sensors,
    Specimen,
    Supply,
    Valve,
    hyst_force,  # noqa: F401  (re-exported for the docs' derivation)
)


@dataclass(frozen=True)
class RubberPad:
    """A bonded square rubber block a x a x t loaded in compression between rigid plates.

    Compression modulus of a bonded block (Gent 1958; Lindley, *Engineering Design with
    Natural Rubber*): E_c = E (1 + 2 k S^2), S = loaded area / free (bulging) area =
    a^2 / (4 a t) = a / (4 t); stiffness K_s = E_c a^2 / t.
    """

    E: float  # Young's modulus [Pa]
    k: float  # hardness-dependent correction of the bonded-block formula [-]
    a: float  # side of the square loaded face [m]
    t: float  # thickness [m]

    @property
    def S(self) -> float:
        """Shape factor [-]."""
        return self.a / (4.0 * self.t)

    @property
    def E_c(self) -> float:
        """Compression modulus of the bonded block [Pa]."""
        return self.E * (1.0 + 2.0 * self.k * self.S**2)

    @property
    def K_s(self) -> float:
        """Compression stiffness [N/m]."""
        return self.E_c * self.a * self.a / self.t

    def strain(self, force: float) -> float:
        """Mean compressive strain [-] under ``force`` [N]."""
        return force / (self.E_c * self.a * self.a)

    def describe(self) -> str:
        return (
            f"bonded pad {self.a * 1e3:g} x {self.a * 1e3:g} x {self.t * 1e3:g} mm, "
            f"E {self.E / 1e6:g} MPa, k {self.k:g}: S = {self.S:.2f}, "
            f"E_c = {self.E_c / 1e6:.2f} MPa, K_s = {self.K_s / 1e6:.2f} MN/m"
        )


#: Rated force of the paper's actuator [N] (stated: 10 kN).
F_RATED = 1e4
#: Design compressive strain of the pad at the rated force (docs/calibration.md, criterion 2).
PAD_STRAIN_LIMIT = 0.10
#: The ``paper`` preset's specimen: Shore A ~60 neoprene (E 4 MPa, k 0.7: middle of the
#: rig-notes ranges), half-inch sheet, the smallest side in 5 mm steps whose strain at the
#: rated 10 kN is at most 10 % (docs/calibration.md).
PAPER_PAD = RubberPad(E=4.0e6, k=0.7, a=0.080, t=0.0125)
#: LuGre seal friction of the ``paper`` preset (docs/calibration.md, criterion 3).
PAPER_FC = 30.0
PAPER_SIGMA0 = PAPER_FC / 30e-6  # presliding displacement F_c / sigma0 = 30 um
PAPER_MP = 10.0
PAPER_ETA = 0.1

STATED, DERIVED, TYPICAL = "stated", "derived", "typical"

#: Source of every value of the ``paper`` preset: dotted field -> (label, reason).
PAPER_SOURCES: dict[str, tuple[str, str]] = {
    "actuator.A_b": (DERIVED, "10 kN actuator at a 20.7 MPa supply: 1e4/20.7e6 = 4.83e-4 m^2"),
    "actuator.A_t": (DERIVED, "symmetric double-ended actuator (stated): A_t = A_b"),
    "actuator.V_b": (DERIVED, "24.6 cm^3 swept + ~15 cm^3 valve and ports: 40 cm^3 (K_h 9.9 MN/m)"),
    "actuator.V_t": (DERIVED, "as V_b (symmetric, piston centred)"),
    "actuator.stroke": (STATED, "102 mm stroke"),
    "actuator.m_p": (TYPICAL, "piston, rod, fixture and oil: 5 to 20 kg"),
    "actuator.beta_e": (STATED, "Table A.1: 850 MPa"),
    "actuator.C_L": (STATED, "Table A.1: 0.5 cm^3/(s MPa)"),
    "actuator.C_Le": (STATED, "external leakage considered negligible (text after Eq 2)"),
    "actuator.g": (STATED, "Eq (9) includes m_p g"),
    "valve.Cv1": (STATED, "Table A.1: 2.80 cm^3/(s mA sqrt(MPa))"),
    "valve.Cv2": (STATED, "Table A.1: 2.73 cm^3/(s mA sqrt(MPa))"),
    "valve.Cv3": (STATED, "Table A.1: 2.77 cm^3/(s mA sqrt(MPa))"),
    "valve.Cv4": (STATED, "Table A.1: 2.70 cm^3/(s mA sqrt(MPa))"),
    "valve.u1": (TYPICAL, "a few % either sign; zero: overlap offsets, underlap limit-cycles"),
    "valve.u2": (TYPICAL, "a few % either sign; zero: overlap offsets, underlap limit-cycles"),
    "valve.u3": (TYPICAL, "a few % either sign; zero: overlap offsets, underlap limit-cycles"),
    "valve.u4": (TYPICAL, "a few % either sign; zero: overlap offsets, underlap limit-cycles"),
    "valve.i_rated": (DERIVED, "19 L/min with Cv = 2.75 at 3.45 MPa per land: 44 to 62 mA"),
    "valve.i_null": (TYPICAL, "null offset assumed trimmed (paper: estimated at calibration)"),
    "valve.dp_lam": (TYPICAL, "laminar transition of sharp-edged orifices near 0.02 MPa"),
    "valve.spool_dynamics": (STATED, "two-stage valve with main spool; neglected by the NLC"),
    "valve.f_n": (TYPICAL, "5 gpm two-stage valves: 80 to 160 Hz; 100 Hz (docs/calibration.md)"),
    "valve.zeta": (TYPICAL, "5 gpm two-stage valves: 0.5 to 0.8; 0.6 (docs/calibration.md)"),
    "specimen.K_s": (DERIVED, f"{PAPER_PAD.describe()} (docs/calibration.md)"),
    "specimen.c_s": (TYPICAL, "0: the rubber's loss is the rate-independent hysteresis (eta)"),
    "specimen.x_s0": (TYPICAL, "specimen unloaded with the piston centred"),
    "specimen.F_hyst": (DERIVED, "from eta: pi eta K_s x_hyst / (2 - tanh 2)"),
    "specimen.x_hyst": (TYPICAL, "Dahl travel 0.1 mm: the loss factor peaks near 0.2 mm"),
    "specimen.eta": (TYPICAL, "rubber loss factor 0.05 to 0.2: 0.1 at 2 x_hyst = 0.2 mm"),
    "friction.model": (TYPICAL, "LuGre: seals show presliding (Canudas de Wit et al. 1995)"),
    "friction.F_c": (TYPICAL, "low-friction fatigue actuator: well under 1 % of 10 kN"),
    "friction.F_s": (TYPICAL, "F_s / F_c = 1.5 (Canudas de Wit et al. 1995)"),
    "friction.v_s": (TYPICAL, "Stribeck velocity 1 mm/s (Canudas de Wit et al. 1995)"),
    "friction.v_eps": (TYPICAL, "tanh model only: smoothing of the Coulomb sign, 1 mm/s"),
    "friction.c_v": (TYPICAL, "viscous friction (LuGre sigma2) small"),
    "friction.sigma0": (TYPICAL, "presliding displacement F_c / sigma0 = 30 um (seals: 10-50 um)"),
    "friction.sigma1": (
        TYPICAL,
        "sqrt(sigma0 m_p), the rule of Canudas de Wit et al. 1995 (their example): "
        "a bristle damping ratio of 0.5 on the moving mass",
    ),
    "supply.p_S": (TYPICAL, "3000 psi, rating pressure of such valves"),
    "supply.p_R": (TYPICAL, "return accumulator: 0.2 to 0.7 MPa"),
    "supply.lines": (STATED, "3.048 m SAE 100R2 hoses manifold -> valve: lumped hose model on"),
    "supply.L_hose": (DERIVED, "rho l / A for 3.048 m of 1/2 inch hose: ~2e7 kg/m^4"),
    "supply.R_hose": (DERIVED, "Hagen-Poiseuille, 3 m of 12.7 mm bore, 26 mPa s oil"),
    "supply.C_hose": (DERIVED, "hose volume 3.9e-4 m^3 over an effective 300 MPa (hose wall)"),
    "sensors.p_noise": (TYPICAL, "off in the preset; studies switch it on"),
    "sensors.p_quant": (TYPICAL, "off in the preset; 16 bit over 34.5 MPa is ~530 Pa"),
    "sensors.x_noise": (TYPICAL, "off in the preset"),
    "sensors.x_quant": (TYPICAL, "off in the preset"),
    "sensors.f_lvdt": (STATED, "LVDT low-passed at 30 Hz, then differentiated"),
    "sensors.lvdt_filter": (STATED, "LVDT low-passed at 30 Hz, then differentiated"),
    "sensors.true_velocity": (STATED, "velocity from the differentiated LVDT, not measured"),
    "sensors.F_noise": (TYPICAL, "no load cell on the rig; used by the load-force NLC only"),
}


def paper() -> RigParams:
    """The paper's fatigue-testing rig (see :data:`PAPER_SOURCES` for every value)."""
    friction = Friction(
        model="lugre",
        F_c=PAPER_FC,
        F_s=1.5 * PAPER_FC,
        v_s=1e-3,
        c_v=300.0,
        sigma0=PAPER_SIGMA0,
        sigma1=math.sqrt(PAPER_SIGMA0 * PAPER_MP),
    )
    specimen = Specimen(K_s=PAPER_PAD.K_s, c_s=0.0, x_hyst=1e-4, eta=PAPER_ETA)
    return RigParams(
        actuator=Actuator(m_p=PAPER_MP),
        specimen=specimen,
        friction=friction,
        supply=Supply(lines=True),
    )


def ideal() -> RigParams:
    """Everything the NLC neglects removed: matched critically-centred ports, no spool lag,
    constant supply, exact velocity, no friction nonlinearity. For analytic tests."""
    cv = 2.75e-6
    valve = Valve(Cv1=cv, Cv2=cv, Cv3=cv, Cv4=cv, spool_dynamics=False, dp_lam=1.0, i_rated=1.0)
    base = RigParams()
    return dataclasses.replace(
        base,
        friction=Friction(model="tanh"),
        valve=valve,
        actuator=Actuator(),
        supply=Supply(lines=False),
        sensors=Sensors(lvdt_filter=False, true_velocity=True),
    )


#: Explicit preset registry used by specs (``rig: {preset: paper}``).
PRESETS: dict[str, Callable[[], RigParams]] = {"paper": paper, "ideal": ideal}
