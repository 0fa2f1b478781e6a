"""Shared fixtures: the nominal case and its run, and a controller model equal to a rig."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from ehbench.control.model import PlantModel
from ehbench.rig.params import RigParams
from ehbench.sim.case import Case

ROOT = Path(__file__).resolve().parents[1]
NOMINAL_SPEC = ROOT / "experiments" / "nominal.yaml"


def _matched_model(rig: RigParams) -> PlantModel:
    """The controller's beliefs set to the rig's truth (valve coefficient: port 1's)."""
    a, v, s = rig.actuator, rig.valve, rig.supply
    return PlantModel(
        beta_e=a.beta_e, Cv=v.Cv1, C_L=a.C_L, p_S=s.p_S, p_R=s.p_R, A_b=a.A_b, A_t=a.A_t,
        V_b=a.V_b, V_t=a.V_t, i_off=v.i_null, i_rated=v.i_rated, m_p=a.m_p,
    )  # fmt: skip


@pytest.fixture(scope="session")
def matched_model() -> Callable[[RigParams], PlantModel]:
    """``matched_model(rig)``: a PlantModel holding the rig's own values."""
    return _matched_model


@pytest.fixture(scope="session")
def nominal_case() -> Case:
    """The base case of ``experiments/nominal.yaml`` (paper rig, NLC, 3 kN pulse)."""
    from ehbench.study.spec import load_spec

    return load_spec(NOMINAL_SPEC).base


@pytest.fixture(scope="session")
def nominal_run(nominal_case: Case):
    """(Trajectory, metrics) of the nominal case with the default RK4 integrator."""
    from ehbench.sim.evaluate import evaluate

    return evaluate(nominal_case)
