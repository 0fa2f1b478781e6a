"""Reproducible "well-tuned" PID and LSFI: minimum ITAE (PID) or the fastest poles (LSFI)
under zero steady-state error, no sustained oscillation, a gain margin of 2 and a delay
margin of one sample, all measured by simulating the closed loop on the case's rig.

The paper compares its NLC with a "well-tuned PID" and an LSFI controller whose gains gave
"no steady state error or oscillations" on the real rig. On a noise-free simulated rig those
two conditions alone let an optimiser raise the PID gains until the loop sits just short of
its stability limit, which no experimenter would run. ehbench adds the robustness margins a
practitioner requires (``docs/controllers.md``, "Tuning", says why these):

**Criteria** (:class:`Criteria`, the same for both controllers). A run *passes* if it is
stable (status ok) and, for every step event (application and removal),
``oscillation_count <= max_oscillations`` (sign changes of F - F_to after the first peak,
0.5 % dead band, :func:`ehbench.sim.metrics.oscillation_count`; 3 or more is the "oscillation"
of CLAIMS C7). A controller meets the criteria if

- its nominal run passes and ``|steady-state error| <= ss_tol |F_to - F_from|`` for every
  event (the metrics' steady-state window);
- **gain margin** >= ``gain_margin`` (2, i.e. 6 dB) at the plant input, the valve current:
  the run with every feedback gain multiplied by ``gain_margin`` (PID: Kp, Ki, Kd; LSFI: K,
  through ``gain_scale``) passes;
- **delay margin** >= ``delay_margin`` samples (1): the run at the nominal gains with that
  much extra computation delay (``sim.delay``) passes.

Both checks run on the rig itself (spool lag, sampling, LVDT filter, supply lines). Gain
margins of 2 to 5 and phase margins of 30 to 60 degrees are the usual requirements
(Astrom and Hagglund, *Advanced PID Control*, ISA 2006); a sensitivity bound Ms <= 2, the
loosest of their MIGO design, implies gm >= 2 and pm >= 29 degrees. The delay
margin is the phase margin in the rig's own terms: one sample of computation delay is in
the range of this hardware (RIG-NOTES). A candidate failing the gain-margin check is graded
by the largest factor in [1, gain_margin] that passes (log bisection,
``margin_bisections`` steps): violation ``log(gain_margin/margin)/log(gain_margin)``.

**PID** (:func:`tune_pid`): objective ITAE, the sum over the step events of the integral of
(t - t_w)|F - F_d| over each event's metrics window [N s^2]. The search is over the PID's
shape (Ti = Kp/Ki, Td = Kd/Kp); each shape is taken at the *largest gain that meets both
margins* (:func:`shape_at_margin`: a downward scan from ``gain_top`` then log bisection), so
every candidate is as robust as required and no more. A deterministic grid of shapes, then
Nelder-Mead (bounded to the grid box) from the best grid point; a relative violation v of
the nominal criteria multiplies the objective by (1 + penalty v). No random numbers: the
same case gives the same gains.

**LSFI** (:func:`tune_lsfi`): a one-parameter family of pole sets, the dominant
(force/integral) pair at natural frequency omega with damping ``zeta_c`` and the hydraulic
pair left at its open-loop eigenvalues on the model (the sum-pressure mode is kept by the
design itself); omega is the fastest that meets the criteria: a log grid from ``omega_lo``
up to ``omega_hi_frac`` x the hydraulic frequency, then log bisection between the fastest
feasible grid point and the next one.

The result records the gains, every criterion with its measured value, the measured gain
margin (bracketed), and the search settings (:func:`result_yaml`);
``ehbench tune SPEC --controller pid|lsfi`` is the command; ``--rule simc|tyreus-luyben``
tunes the PID by a published rule from a measured plant model instead (:mod:`ehbench.tune.rules`;
``--rule min-itae``, the default, is the search above).
"""

from __future__ import annotations

from collections.abc import Callable

from ehbench.sim.case import Case
from ehbench.tune.criteria import Criteria, LSFITuneSettings, TuneSettings
from ehbench.tune.lsfi import LSFITuneResult, base_lsfi, lsfi_family, lsfi_grid, tune_lsfi
from ehbench.tune.margins import (
    KIND_OF,
    Bench,
    Checks,
    Evaluation,
    check_case,
    evaluate,
    itae,
    passes,
    run,
    scaled,
    step_measures,
)
from ehbench.tune.pid import (
    Shape,
    TuneResult,
    base_pid,
    gain_unit,
    grid_points,
    pid_of,
    shape_at_margin,
    tune_pid,
)
from ehbench.tune.provenance import provenance, result_dict, result_yaml
from ehbench.tune.rules import (
    RULES,
    IPDModel,
    RuleResult,
    RuleSettings,
    Ultimate,
    fit_ipd,
    parallel,
    simc_pi,
    tune_rule,
    tyreus_luyben,
)

__all__ = [
    "Bench", "Checks", "Criteria", "Evaluation", "IPDModel", "KIND_OF", "LSFITuneResult",
    "LSFITuneSettings", "RULES", "RuleResult", "RuleSettings", "Shape", "TUNERS", "TuneResult",
    "TuneSettings", "Ultimate", "base_lsfi", "base_pid", "check_case", "evaluate", "fit_ipd",
    "gain_unit", "grid_points", "itae", "lsfi_family", "lsfi_grid", "parallel", "passes",
    "pid_of", "provenance", "result_dict", "result_yaml", "run", "scaled", "shape_at_margin",
    "simc_pi", "step_measures", "tune_lsfi", "tune_pid", "tune_pid_by", "tune_rule",
    "tyreus_luyben",
]  # fmt: skip

#: Tuning routines by controller kind (``ehbench tune --controller KIND``).
TUNERS: dict[str, Callable[[Case], TuneResult | LSFITuneResult]] = {
    "pid": tune_pid,
    "lsfi": tune_lsfi,
}


def tune_pid_by(case: Case, rule: str) -> TuneResult | RuleResult:
    """The PID of ``rule`` (one of :data:`RULES`; 'min-itae' is :func:`tune_pid`)."""
    return tune_pid(case) if rule == "min-itae" else tune_rule(case, rule)
