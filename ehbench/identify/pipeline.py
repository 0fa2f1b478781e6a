"""The identification chain (package docstring): chirps simulated on the rig, records
prepared, (the spool, then) both chambers fitted, the fits combined."""

from __future__ import annotations

import math

import numpy as np

from ehbench.identify.estimate import (
    estimates,
    fit_records,
    fit_spool,
    joint_covariance,
    spool_of_q,
    spool_parameters,
)
from ehbench.identify.regressors import hold_noise, prepare, record, record_noise
from ehbench.identify.result import IdentifyResult
from ehbench.identify.schema import Analysis, IdentifySpec, experiment_cases


def hac_lags(analysis: Analysis, Ts: float) -> int:
    """Newey-West lags: as given, or 2 / (cutoff Ts), the Butterworth's correlation length."""
    return analysis.hac_lags or int(math.ceil(2.0 / (analysis.cutoff * Ts)))


def identify(spec: IdentifySpec, printed_signs: bool = False) -> IdentifyResult:
    """Run every chirp on the rig, fit (the spool, then) both chambers of every record,
    combine. ``printed_signs`` uses the D2, D4 signs as printed in Eqs (44)-(45)."""
    from ehbench.sim.simulate import simulate

    a, k = spec.analysis, spec.known
    records = [record(simulate(c), c, a) for c in experiment_cases(spec)]
    var, var_var = 0.0, 0.0
    if a.bias_correction:
        var, var_var = (record_noise(records, a.supply == "measured")
                        if a.noise_from == "record" else hold_noise(records))  # fmt: skip
    preps = [prepare(rec, k, a, var) for rec in records]
    q = fit_spool(preps, k, a, printed_signs) if spool_parameters(a) else np.zeros(0)
    spool = (math.nan, math.nan) if a.spool == "none" else spool_of_q(k, q)
    regs, fits, _ = fit_records(preps, k, a, spool, printed_signs)
    joint = joint_covariance(preps, regs, fits, k, a, q, hac_lags(a, spec.sim.Ts), var_var,
                             printed_signs)  # fmt: skip
    return IdentifyResult(spec, estimates(joint, k, spec.rig), tuple(fits), spool)
