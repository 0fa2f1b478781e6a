"""The controller's own model of the plant (its beliefs), separate from the rig's truth.

Mismatch between :class:`PlantModel` and :class:`ehbench.rig.params.RigParams` is what the
robustness studies vary. Defaults are the paper's nominal controller values (Table A.1 with
the per-port valve coefficients averaged to Cv = 2.75 cm^3/(s mA sqrt(MPa))).
"""

from __future__ import annotations

from dataclasses import dataclass

from ehbench.core.fields import check_bounds, fld
from ehbench.rig.params import CV_UNIT
from ehbench.rig.presets import PAPER_PAD


@dataclass(frozen=True)
class PlantModel:
    """Plant values the model-based controllers use (SI)."""

    beta_e: float = fld(
        850e6,
        "Pa",
        "effective bulk modulus (Table A.1)",
        lo=0.0,
        lo_open=True,
        plausible=(1e8, 5e9),
        shown="MPa",
    )
    Cv: float = fld(
        2.75e-6,
        CV_UNIT,
        "single valve coefficient (mean of Table A.1)",
        lo=0.0,
        lo_open=True,
        plausible=(1e-7, 5e-5),
        shown="cm^3/(s*mA*MPa^0.5)",
    )
    C_L: float = fld(
        5e-13,
        "m^3/(s*Pa)",
        "internal leakage coefficient (Table A.1)",
        plausible=(-1e-11, 1e-11),
        shown="cm^3/(s*MPa)",
    )
    p_S: float = fld(
        20.7e6,
        "Pa",
        "supply pressure at the valve",
        lo=0.0,
        lo_open=True,
        plausible=(1e6, 5e7),
        shown="MPa",
    )
    p_R: float = fld(
        0.3e6, "Pa", "return pressure at the valve", lo=0.0, plausible=(1e4, 5e6), shown="MPa"
    )
    A_b: float = fld(
        4.83e-4,
        "m^2",
        "bottom piston area",
        lo=0.0,
        lo_open=True,
        plausible=(5e-5, 5e-3),
        shown="cm^2",
    )
    A_t: float = fld(
        4.83e-4,
        "m^2",
        "top piston area",
        lo=0.0,
        lo_open=True,
        plausible=(5e-5, 5e-3),
        shown="cm^2",
    )
    V_b: float = fld(
        4.0e-5,
        "m^3",
        "bottom chamber volume at x_p = 0",
        lo=0.0,
        lo_open=True,
        plausible=(5e-6, 1e-3),
        shown="cm^3",
    )
    V_t: float = fld(
        4.0e-5,
        "m^3",
        "top chamber volume at x_p = 0",
        lo=0.0,
        lo_open=True,
        plausible=(5e-6, 1e-3),
        shown="cm^3",
    )
    i_off: float = fld(
        0.0, "A", "current offset i_v,off, Eq (10)", plausible=(-5e-3, 5e-3), shown="mA"
    )
    i_rated: float = fld(
        0.05, "A", "command saturation", lo=0.0, lo_open=True, plausible=(1e-3, 1.0), shown="mA"
    )
    m_p: float = fld(
        10.0,
        "kg",
        "moving mass (LSFI, load-force NLC)",
        lo=0.0,
        lo_open=True,
        plausible=(0.5, 500.0),
        shown="kg",
    )
    K_s: float = fld(
        PAPER_PAD.K_s,
        "N/m",
        "specimen stiffness (LSFI design): the paper preset's pad",
        lo=0.0,
        plausible=(1e5, 1e9),
        shown="MN/m",
    )
    c_s: float = fld(
        1000.0,
        "N*s/m",
        "specimen damping (LSFI design)",
        lo=0.0,
        plausible=(0.0, 1e6),
        shown="N*s/m",
    )
    c_v: float = fld(
        300.0,
        "N*s/m",
        "viscous friction (LSFI, load-force NLC)",
        lo=0.0,
        plausible=(0.0, 1e6),
        shown="N*s/m",
    )
    F_c: float = fld(
        30.0,
        "N",
        "Coulomb friction estimate (load-force NLC)",
        lo=0.0,
        plausible=(0.0, 2e3),
        shown="N",
    )

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.p_R >= self.p_S:
            raise ValueError(f"p_R: {self.p_R!r} is not < p_S = {self.p_S!r} [Pa]")


#: Field order of the packed model vector shared by the compiled controllers.
MODEL_FIELDS = (
    "beta_e", "Cv", "C_L", "p_S", "p_R", "A_b", "A_t", "V_b", "V_t", "i_off", "i_rated",
    "m_p", "K_s", "c_s", "c_v", "F_c",
)  # fmt: skip
(
    M_BETA, M_CV, M_CL, M_PS, M_PR, M_AB, M_AT, M_VB, M_VT, M_IOFF, M_IRATED,
    M_MP, M_KS, M_CS, M_CVISC, M_FC,
) = range(len(MODEL_FIELDS))  # fmt: skip
N_MODEL = len(MODEL_FIELDS)


def pack_model(model: PlantModel) -> list[float]:
    """The model values in :data:`MODEL_FIELDS` order (the head of every controller vector)."""
    return [float(getattr(model, name)) for name in MODEL_FIELDS]
