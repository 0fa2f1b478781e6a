"""Grey-box identification of beta_e, Cv_1..4 and C_L from closed-loop position chirps.

The paper's appendix (Eqs 42-49, Table A.1): the chamber continuity equations (1)-(2) with
the orifice flows (11)-(12) and the leakage (3) are linear in (1/beta, Cv_i, Cv_j, C_L) for
each chamber, so each chamber is a least-squares problem over the sampled data. The chain:

    load_identify_spec (schema) -> experiment_cases -> simulate -> record -> prepare
      -> [fit_spool] -> fit_records (per chamber and record) -> joint_covariance
      -> estimates (averaged as the paper) -> write_outputs / plot_residuals

:func:`identify` runs it; ``docs/identification.md`` derives the rows and reports the
accuracy. Modules: :mod:`~ehbench.identify.schema` (spec and experiments),
:mod:`~ehbench.identify.regressors` (records to rows), :mod:`~ehbench.identify.estimate`
(least squares, spool fit, covariance), :mod:`~ehbench.identify.output` (files, figure).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import norm

from ehbench.control.model import PlantModel
from ehbench.identify.estimate import (
    ChirpFit,
    Row,
    estimates,
    fit_records,
    fit_spool,
    joint_covariance,
    spool_of_q,
    spool_parameters,
)
from ehbench.identify.output import format_table, plot_residuals, write_outputs
from ehbench.identify.regressors import hold_noise, prepare, record
from ehbench.identify.schema import (
    Analysis,
    ChirpSpec,
    Experiment,
    IdentifySpec,
    Known,
    build_identify_spec,
    experiment_cases,
    load_identify_spec,
)

__all__ = [
    "Analysis", "ChirpSpec", "Experiment", "IdentifyResult", "IdentifySpec", "Known",
    "build_identify_spec", "experiment_cases", "format_table", "identify",
    "load_identify_spec", "plot_residuals", "write_outputs",
]  # fmt: skip


@dataclass(frozen=True, eq=False)
class IdentifyResult:
    """Estimates with standard errors, the per-record fits (residuals), the spool used
    (f_n [Hz], zeta) and the spec that produced them."""

    spec: IdentifySpec
    rows: tuple[Row, ...]
    fits: tuple[ChirpFit, ...] = field(repr=False)
    spool: tuple[float, float] = (math.nan, math.nan)

    def row(self, name: str) -> Row:
        """The row called ``name`` (``beta_e``, ``Cv1``, ``C_L``, ...)."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(name)

    @property
    def z(self) -> float:
        """Normal quantile of the two-sided confidence level."""
        return float(norm.ppf(0.5 + self.spec.analysis.confidence / 2))

    def model(self, base: PlantModel | None = None) -> PlantModel:
        """The controller's beliefs with the identified beta_e, Cv and C_L."""
        return dataclasses.replace(
            base or PlantModel(),
            beta_e=self.row("beta_e").value,
            Cv=self.row("Cv").value,
            C_L=self.row("C_L").value,
        )


def hac_lags(analysis: Analysis, Ts: float) -> int:
    """Newey-West lags: as given, or 2 / (cutoff Ts), the Butterworth's correlation length."""
    return analysis.hac_lags or int(math.ceil(2.0 / (analysis.cutoff * Ts)))


def identify(spec: IdentifySpec, printed_signs: bool = False) -> IdentifyResult:
    """Run every chirp on the rig, fit (the spool, then) both chambers of every record,
    combine. ``printed_signs`` uses the D2, D4 signs as printed in Eqs (44)-(45)."""
    from ehbench.sim.simulate import simulate

    a, k = spec.analysis, spec.known
    records = [record(simulate(c), c, a) for c in experiment_cases(spec)]
    var = hold_noise(records) if a.bias_correction else 0.0
    preps = [prepare(rec, k, a, var) for rec in records]
    q = fit_spool(preps, k, a, printed_signs) if spool_parameters(a) else np.zeros(0)
    spool = (math.nan, math.nan) if a.spool == "none" else spool_of_q(k, q)
    regs, fits, _ = fit_records(preps, k, a, spool, printed_signs)
    joint = joint_covariance(preps, regs, fits, k, a, q, hac_lags(a, spec.sim.Ts),
                             printed_signs)  # fmt: skip
    return IdentifyResult(spec, estimates(joint, k, spec.rig), tuple(fits), spool)
