"""The record of a tuning: the controller section and how it was found, as a plain dict or
YAML (``ehbench tune`` prints it), and where it came from (provenance)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from typing import Any

import yaml

from ehbench.core.clock import today_iso
from ehbench.tune.criteria import Criteria
from ehbench.tune.lsfi import LSFITuneResult
from ehbench.tune.margins import Evaluation
from ehbench.tune.pid import TuneResult
from ehbench.tune.rules import RuleResult


def _plain(obj: Any) -> Any:
    """Tuples as lists, recursively (for YAML)."""
    if isinstance(obj, (tuple, list)):
        return [_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    return obj


def _num(v: float) -> float | str:
    """YAML-safe number: inf and nan as strings."""
    return float(v) if math.isfinite(v) else str(v)


def _criteria_dict(ev: Evaluation, c: Criteria) -> dict[str, Any]:
    return {
        "steady_state_error_frac": _num(ev.ss_error_frac),
        "steady_state_error_bound": c.ss_tol,
        "oscillation_count": _num(ev.oscillations),
        "oscillation_count_bound": c.max_oscillations,
        "status": ev.status,
        "gain_margin_required": c.gain_margin,
        "gain_margin_met": _num(ev.margin),
        "at_gain_margin": {
            "status": ev.margin_status,
            "oscillation_count": _num(ev.margin_oscillations),
        },  # fmt: skip
        "delay_margin_required_samples": c.delay_margin,
        "with_extra_delay": {
            "status": ev.delay_status,
            "oscillation_count": _num(ev.delay_oscillations),
        },  # fmt: skip
        "feasible": ev.feasible(c),
    }


def _pid_dict(r: TuneResult) -> dict[str, Any]:
    p, ev, s = r.params, r.evaluation, r.settings
    sh, gb = r.shape, r.grid_best
    return {
        "controller": {"kind": "pid", "Kp": p.Kp, "Ki": p.Ki, "Kd": p.Kd, "tau_d": p.tau_d},
        "tuning": {
            "method": "minimum ITAE over the PID shape (Ti = Kp/Ki, Td = Kd/Kp), each shape "
            "at the largest gain meeting gain margin 2 and delay margin 1 sample by "
            "simulation; zero steady-state error and no sustained oscillation at the "
            "nominal gains; grid, then Nelder-Mead (ehbench.tune)",
            "objective_itae_Ns2": ev.itae,
            "Ti_s": 10.0**sh.log_ti,
            "Td_s": 10.0**sh.log_td,
            "gain_x_Kp0": sh.gain,
            "gain_capped": sh.capped,
            "criteria": _criteria_dict(ev, s.criteria),
            "checks": {
                "gain_margin_between": [_num(r.checks.margin_lo), _num(r.checks.margin_hi)],
                "itae_with_gains_scaled": {f"x{f}": v for f, v in r.ray},
            },
            "grid_best": {
                "Ti_s": 10.0**gb.log_ti,
                "Td_s": 10.0**gb.log_td,
                "gain_x_Kp0": gb.gain,
                "objective_itae_Ns2": _num(gb.evaluation.itae),
            },  # fmt: skip
            "optimiser": {
                **dataclasses.asdict(s),
                "shapes": r.n_shapes,
                "simulations": r.n_simulations,
                "converged": r.converged,
                "message": r.message,
            },
        },
    }


def _lsfi_dict(r: LSFITuneResult) -> dict[str, Any]:
    p, ev, s = r.params, r.evaluation, r.settings
    c = s.criteria
    return {
        "controller": {
            "kind": "lsfi",
            "design": "poles",
            "wn": list(p.wn),
            "zeta": list(p.zeta),
        },  # fmt: skip
        "tuning": {
            "method": "fastest dominant pole pair (omega, zeta_c), hydraulic pair at its "
            "open-loop eigenvalues, meeting zero steady-state error, no sustained "
            "oscillation, gain margin 2 and delay margin 1 sample by simulation; log grid "
            "then bisection (ehbench.tune)",
            "omega_rad_s": p.wn[0],
            "capped_at_grid_top": r.capped,
            "hydraulic_pair": {"wn_rad_s": r.hydraulic[0], "zeta": r.hydraulic[1]},
            "objective_itae_Ns2": _num(ev.itae),
            "criteria": _criteria_dict(ev, c),
            "checks": {
                "gain_margin_between": [_num(r.checks.margin_lo), _num(r.checks.margin_hi)]
            },  # fmt: skip
            "scan": [
                {
                    "omega_rad_s": w,
                    "feasible": e.feasible(c),
                    "itae_Ns2": _num(e.itae),
                    "oscillation_count": _num(e.oscillations),
                    "steady_state_error_frac": _num(e.ss_error_frac),
                    "gain_margin_met": _num(e.margin),
                    "delay_passes": e.delay_passes(c),
                }
                for w, e in r.scan
            ],  # fmt: skip
            "optimiser": {**dataclasses.asdict(s), "simulations": r.n_simulations},
        },
    }


def _rule_dict(r: RuleResult) -> dict[str, Any]:
    p, ev, s, m, u = r.params, r.evaluation, r.settings, r.model, r.ultimate
    rule = {
        "simc": "SIMC PI for an integrating process with delay (Skogestad 2003, J. Process "
        "Control 13:291-309): Kc = 1/(k' (tau_c + theta)), tau_I = 4 (tau_c + theta); "
        "theta = Pu/4 from the ultimate-gain test, k' from the step test; tau_c the first "
        "of tau_c_factors x theta meeting the criteria",
        "tyreus-luyben": "Tyreus-Luyben PID (Tyreus and Luyben 1992): Kc = Ku/2.2, "
        "tau_I = 2.2 Pu, tau_D = Pu/6.3 from the ultimate-gain test",
    }[r.rule]
    return {
        "controller": {"kind": "pid", "Kp": p.Kp, "Ki": p.Ki, "Kd": p.Kd, "tau_d": p.tau_d},
        "tuning": {
            "method": rule,
            "rule": r.rule,
            "plant": {
                "k_prime_N_per_As": m.k_prime,
                "theta_step_test_s": m.theta,
                "step_test_residual": m.residual,
                "step_test_window_s": [m.t_start, m.t_stop],
                "Ku_A_per_N": u.ku,
                "Ku_between": [u.ku_lo, u.ku_hi],
                "Pu_s": _num(u.pu),
                "theta_effective_s": u.pu / 4.0,
                "Ku_of_step_model_A_per_N": _num(m.ku),
            },
            "Kc_A_per_N": r.kc,
            "tau_I_s": r.tau_i,
            "tau_D_s": r.tau_d_rule,
            "tau_c_s": _num(r.tau_c),
            "tau_c_tried": [{"tau_c_over_theta": f, "feasible": ok} for f, ok in r.tau_c_tried],
            "overshoot_pct": _num(r.overshoot_pct),
            "objective_itae_Ns2": _num(ev.itae),
            "criteria": _criteria_dict(ev, s.criteria),
            "checks": {
                "gain_margin_between": [_num(r.checks.margin_lo), _num(r.checks.margin_hi)]
            },  # fmt: skip
            "settings": {**dataclasses.asdict(s), "simulations": r.n_simulations},
        },
    }


def result_dict(r: TuneResult | LSFITuneResult | RuleResult,
                provenance: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """Plain dict of a tuning result: the controller section and the tuning record (with
    ``provenance`` under ``tuning.provenance`` if given)."""
    if isinstance(r, RuleResult):
        d = _rule_dict(r)
    else:
        d = _pid_dict(r) if isinstance(r, TuneResult) else _lsfi_dict(r)
    if provenance is not None:
        d["tuning"]["provenance"] = dict(provenance)
    return _plain(d)


def provenance(spec: Any, command: str) -> dict[str, Any]:
    """Where a tuning came from: date, command, spec name, rig preset and a digest of the
    rig's full parameter set (``spec`` an :class:`ehbench.study.spec.Spec`)."""
    rig = spec.doc.get("rig") or {}
    text = json.dumps(dataclasses.asdict(spec.base.rig), sort_keys=True, default=list)
    return {
        "date": today_iso(),
        "command": command,
        "spec": spec.name,
        "rig_preset": rig.get("preset", "(none)") if isinstance(rig, dict) else "(none)",
        "rig_digest": hashlib.sha256(text.encode()).hexdigest()[:16],
    }


def result_yaml(r: TuneResult | LSFITuneResult | RuleResult, header: str = "",
                provenance: dict[str, Any] | None = None) -> str:  # fmt: skip
    """The result as YAML, with an optional comment header (for example the command)."""
    text = yaml.safe_dump(result_dict(r, provenance), sort_keys=False, width=100)
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    return "\n".join([*lines, text])
