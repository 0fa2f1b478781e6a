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
(least squares, spool fit, covariance), :mod:`~ehbench.identify.output` (files, figure),
:mod:`~ehbench.identify.result` (the result), :mod:`~ehbench.identify.pipeline` (the chain).
"""

from __future__ import annotations

from ehbench.identify.output import format_table, plot_residuals, write_outputs
from ehbench.identify.pipeline import hac_lags, identify
from ehbench.identify.result import IdentifyResult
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
    "build_identify_spec", "experiment_cases", "format_table", "hac_lags", "identify",
    "load_identify_spec", "plot_residuals", "write_outputs",
]  # fmt: skip
