"""Shared fixtures: the nominal case and its run, a controller model equal to a rig; the
hypothesis profile."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import settings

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


# --- hypothesis: reproducible, and nothing written into the repository ------------------------
# "ci" (the default, and what CI=... selects): derandomised examples (the same every run) and
# no example database. Hypothesis also caches the constants of the source files it reads in
# its storage directory (.hypothesis/ under the working directory): pointed at the temp dir,
# so no .hypothesis/ appears in the repository. HYPOTHESIS_PROFILE=explore draws random
# examples, still without a database, for a local hunt.
# pint's unit-definition cache (ehbench.core.units.registry) in the temp dir, not the home
os.environ.setdefault("EHBENCH_UNIT_CACHE", str(Path(tempfile.gettempdir()) / "ehbench-units"))
os.environ.setdefault(
    "HYPOTHESIS_STORAGE_DIRECTORY", str(Path(tempfile.gettempdir()) / "ehbench-hypothesis")
)
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False, database=None, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
