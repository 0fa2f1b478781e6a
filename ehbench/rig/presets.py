"""Rig presets, each value labelled *stated*, *derived* or *typical* with its reason.

``paper`` is the fatigue-testing rig of the paper (``docs/rig-notes.md``): stated values
from the paper, derived values computed from them, typical values inside the ranges of that
class of hardware. ``ideal`` removes every effect the controller neglects; it exists for the
analytic tests (an ideal plant under the NLC follows de/dt = -k_o e).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from ehbench.rig.params import Actuator, RigParams, Sensors, Supply, Valve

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
    "specimen.K_s": (TYPICAL, "neoprene pad 0.3 to 5 MN/m; the stiff end (docs/calibration.md)"),
    "specimen.c_s": (TYPICAL, "rubber loss factor ~0.1 near 80 Hz at 5 MN/m: 1000 N s/m"),
    "specimen.x_s0": (TYPICAL, "specimen unloaded with the piston centred"),
    "specimen.F_hyst": (TYPICAL, "hysteresis optional (neoprene is hysteretic): off"),
    "specimen.x_hyst": (TYPICAL, "Dahl characteristic travel, used only when F_hyst > 0"),
    "friction.F_c": (TYPICAL, "low-friction fatigue actuator: well under 1 % of 10 kN"),
    "friction.F_s": (TYPICAL, "no Stribeck bump by default (F_s = F_c)"),
    "friction.v_s": (TYPICAL, "Stribeck velocity, used only when F_s != F_c"),
    "friction.v_eps": (TYPICAL, "smoothing of the Coulomb sign, 1 mm/s"),
    "friction.c_v": (TYPICAL, "viscous friction small"),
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
    return RigParams(supply=Supply(lines=True))


def ideal() -> RigParams:
    """Everything the NLC neglects removed: matched critically-centred ports, no spool lag,
    constant supply, exact velocity, no friction nonlinearity. For analytic tests."""
    cv = 2.75e-6
    valve = Valve(Cv1=cv, Cv2=cv, Cv3=cv, Cv4=cv, spool_dynamics=False, dp_lam=1.0, i_rated=1.0)
    base = RigParams()
    return dataclasses.replace(
        base,
        valve=valve,
        actuator=Actuator(),
        supply=Supply(lines=False),
        sensors=Sensors(lvdt_filter=False, true_velocity=True),
    )


#: Explicit preset registry used by specs (``rig: {preset: paper}``).
PRESETS: dict[str, Callable[[], RigParams]] = {"paper": paper, "ideal": ideal}
