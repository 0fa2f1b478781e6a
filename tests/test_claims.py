"""The claims of CLAIMS.md on synthetic records with known answers: each claim holds on one
set of numbers, fails on another (the failing one fails), and is undecided (None) when the
data it needs are missing."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from ehbench.analysis import claims as cl
from ehbench.analysis.claims import CaseInfo, Evidence
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import RunRecord

STEP = 3000.0  # [N]
TABLE_A1_PORTS = (2.80e-6, 2.73e-6, 2.77e-6, 2.70e-6)
EQUAL_PORTS = (2.75e-6,) * 4
REF_RISE = 0.0439  # the reference's own 10-90 % rise at T = 0.02 s [s]
NOMINAL = {
    "overshoot_pct": 0.5,
    "lag_s": 0.002,
    "lag_s_down": 0.002,
    "ref_rise_time_s": REF_RISE,
    "max_error_N": 80.0,
    "oscillates": 0.0,
    "band_exits": 0.0,
    "rise_time_s": 0.040,
    "settling_time_s": 0.030,
    "steady_state_error_N": 3.0,
    "peak_current_mA": 20.0,
    "max_travel_mm": 2.0,
    "oscillation_count": 0.0,
    "overshoot_pct_down": 0.5,
    "rise_time_s_down": 0.040,
    "settling_time_s_down": 0.030,
    "steady_state_error_N_down": 0.0,
    "peak_current_mA_down": 15.0,
}
CLAIMS_MD = Path(__file__).resolve().parents[1] / "docs" / "claims.md"


def rec(
    study: str,
    run_id: str,
    controller: str = "nlc",
    params: dict | None = None,
    given: dict | None = None,
    status: str = "ok",
    verdict: str | None = None,
    **metrics: float,
) -> RunRecord:
    """A record with the nominal metrics, overridden by ``metrics``; NaN for the rest; its
    verdict 'ok' for an ok run (else 'unstable' or 'error') unless given."""
    m = dict.fromkeys(ALL_METRIC_KEYS, math.nan)
    if status == "ok":
        m.update(NOMINAL)
    m.update(metrics)
    if verdict is None:
        verdict = "ok" if status == "ok" else status.split(":")[0]
    label = f"{study}: {run_id}"
    return RunRecord(
        run_id, study, 0, label, controller, params or {}, given or {}, status, "", m, verdict
    )


def evidence(
    *records: RunRecord,
    ports: dict[str, tuple] | None = None,
    integrators: dict[str, str] | None = None,
) -> Evidence:
    groups: dict[str, list[RunRecord]] = {}
    for r in records:
        groups.setdefault(r.study, []).append(r)
    cases = {
        r.run_id: CaseInfo(
            STEP,
            (ports or {}).get(r.run_id, TABLE_A1_PORTS),
            (integrators or {}).get(r.run_id, "rk4"),
        )
        for r in records
    }
    return Evidence({k: tuple(v) for k, v in groups.items()}, cases)


def verdict(claim_id: str, ev: Evidence) -> cl.ClaimResult:
    spec = next(s for s in cl.CLAIMS if s.id == claim_id)
    return cl.evaluate_claim(spec, ev)


def comparison(
    nlc: dict | None = None,
    pid: dict | None = None,
    lsfi: dict | None = None,
    pid_status: str = "ok",
) -> list[RunRecord]:
    return [
        rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"}, **(nlc or {})),
        rec(
            "comparison", "pid", "pid", {"controller.kind": "pid"}, status=pid_status, **(pid or {})
        ),
        rec("comparison", "lsfi", "lsfi", {"controller.kind": "lsfi"}, **(lsfi or {})),
    ]


GOOD_PID = {
    "overshoot_pct": 4.0,
    "steady_state_error_N": 15.0,
    "max_travel_mm": 3.0,
    "peak_current_mA": 30.0,
    "settling_time_s": 0.060,
}
GOOD_LSFI = {
    "overshoot_pct": 0.0,
    "lag_s": 0.0140,  # > 2 ms + 0.25 x 43.9 ms = 12.975 ms
    "settling_time_s": 0.040,
    "max_travel_mm": 2.01,
    "peak_current_mA": 15.0,
}


# --- C1..C5: the comparison ---


def test_c1_holds_fails_and_undecided():
    res = verdict("C1", evidence(*comparison()))
    assert res.holds is True and "FAILS" not in res.detail
    bad = verdict("C1", evidence(*comparison(nlc={"overshoot_pct": 2.5})))
    assert bad.holds is False and bad.numbers["nlc_overshoot_pct"] == 2.5
    assert verdict("C1", evidence(rec("cv", "x"))).holds is None
    # the nominal falls back to ko at 750 when there is no comparison
    ko = rec("ko", "k750", params={cl.KO_KEY: 750.0}, overshoot_pct=3.0)
    assert verdict("C1", evidence(ko)).holds is False


def test_c1_needs_the_verdict_ok():
    cycling = rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"}, verdict="limit_cycle")
    res = verdict("C1", evidence(cycling))
    assert res.holds is False and "'limit_cycle' is 'ok' [FAILS]" in res.detail
    assert "<= 2.0 % [ok]" in res.detail  # the overshoot sub-test prints its own verdict
    old = rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"}, verdict="n/a")
    res = verdict("C1", evidence(old))
    assert res.holds is None and "verdict" in res.detail


def test_c1_unstable_nominal_is_undecided():
    r = rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"}, status="unstable: x")
    res = verdict("C1", evidence(r))
    assert res.holds is None and "unstable" in res.detail


def test_c2():
    assert verdict("C2", evidence(*comparison(pid=GOOD_PID))).holds is True
    # 3.4 is not above 0.5 + 3
    assert (
        verdict("C2", evidence(*comparison(pid={**GOOD_PID, "overshoot_pct": 3.4}))).holds is False
    )
    # 45 N is 1.5 % of the 3 kN step
    res = verdict("C2", evidence(*comparison(pid={**GOOD_PID, "steady_state_error_N": -45.0})))
    assert res.holds is False and res.numbers["pid_ss_error_pct_of_step"] == pytest.approx(1.5)
    assert verdict("C2", evidence(*comparison()[:1])).holds is None


def test_c3():
    assert verdict("C3", evidence(*comparison(pid=GOOD_PID))).holds is True
    low_current = {**GOOD_PID, "peak_current_mA": 19.0}
    assert verdict("C3", evidence(*comparison(pid=low_current))).holds is False
    tie_travel = {**GOOD_PID, "max_travel_mm": 2.0}  # equal to NLC's: not the largest
    assert verdict("C3", evidence(*comparison(pid=tie_travel))).holds is False
    assert verdict("C3", evidence(*comparison(pid=GOOD_PID, pid_status="error"))).holds is None


def test_c4():
    res = verdict("C4", evidence(*comparison(lsfi=GOOD_LSFI)))
    assert res.holds is True and res.numbers["ref_rise_s"] == REF_RISE
    quick = {**GOOD_LSFI, "lag_s": 0.0125}  # < 2 ms + 10.975 ms
    res = verdict("C4", evidence(*comparison(lsfi=quick)))
    assert res.holds is False and "[FAILS]" in res.detail.split(";")[0]
    far = {**GOOD_LSFI, "max_travel_mm": 2.03}  # > 1.01 x 2.0
    assert verdict("C4", evidence(*comparison(lsfi=far))).holds is False
    early = {**GOOD_LSFI, "settling_time_s": 0.037}  # < 1.25 x 30 ms
    assert verdict("C4", evidence(*comparison(lsfi=early))).holds is False
    # an LSFI that never settles is slower than any settling time
    never = {**GOOD_LSFI, "settling_time_s": math.nan}
    res = verdict("C4", evidence(*comparison(lsfi=never)))
    assert res.holds is True and res.numbers["lsfi_settling_s"] == math.inf
    # the margin is 25 % of the nominal run's stored reference rise, not a constant
    slow_ref = comparison(nlc={"ref_rise_time_s": 0.060}, lsfi=GOOD_LSFI)  # margin 15 ms
    assert verdict("C4", evidence(*slow_ref)).holds is False


def test_c5():
    ev = evidence(*comparison(pid=GOOD_PID, lsfi=GOOD_LSFI))
    assert verdict("C5", ev).holds is True
    quick_pid = {**GOOD_PID, "settling_time_s": 0.025}
    assert verdict("C5", evidence(*comparison(pid=quick_pid, lsfi=GOOD_LSFI))).holds is False
    unsettled = comparison(nlc={"settling_time_s": math.nan}, pid=GOOD_PID, lsfi=GOOD_LSFI)
    assert verdict("C5", evidence(*unsettled)).holds is False
    hungry = comparison(nlc={"peak_current_mA": 31.0}, pid=GOOD_PID, lsfi=GOOD_LSFI)
    assert verdict("C5", evidence(*hungry)).holds is False


# --- C6, C7: the k_o sweep ---


def ko_sweep(values: dict[float, dict]) -> list[RunRecord]:
    return [rec("ko", f"k{k:g}", params={cl.KO_KEY: float(k)}, **m) for k, m in values.items()]


GOOD_KO = {
    250: {"lag_s": 0.0030, "peak_current_mA": 12.0},
    500: {"lag_s": 0.0025, "peak_current_mA": 16.0},
    750: {"lag_s": 0.0020, "peak_current_mA": 20.0},
    1000: {"lag_s": 0.0021, "peak_current_mA": 19.5},  # +0.1 ms = 5 % of 2 ms, -2.5 %
    1500: {"lag_s": 0.0015, "peak_current_mA": 26.0, "overshoot_pct": 6.0},
}


def test_c6():
    res = verdict("C6", evidence(*ko_sweep(GOOD_KO)))
    assert res.holds is True and "FAILS" not in res.detail
    falling_current = {**GOOD_KO, 1500: {"lag_s": 0.0015, "peak_current_mA": 18.0}}
    assert verdict("C6", evidence(*ko_sweep(falling_current))).holds is False
    small_drop = {**GOOD_KO, 250: {"lag_s": 0.0024, "peak_current_mA": 12.0}}  # 0.9 ms
    res = verdict("C6", evidence(*ko_sweep(small_drop)))
    assert res.holds is False and "= 0.90 ms >= 1.00 ms [FAILS]" in res.detail
    missing = {k: v for k, v in GOOD_KO.items() if k != 250}
    res = verdict("C6", evidence(*ko_sweep(missing)))
    assert res.holds is None and "250" in res.detail


def test_c6_lag_allowance_between_neighbours():
    base = {k: {**v} for k, v in GOOD_KO.items()}
    base[750]["lag_s"], base[1000]["lag_s"] = 0.00040, 0.00044  # +0.04 ms < 0.05 ms floor
    base[1500]["lag_s"] = 0.0002
    res = verdict("C6", evidence(*ko_sweep(base)))
    assert res.holds is True, res.detail
    base[1000]["lag_s"] = 0.00046  # +0.06 ms: above 0.05 ms and 5 %
    res = verdict("C6", evidence(*ko_sweep(base)))
    assert res.holds is False and "[FAILS: 750->1000 +0.06 ms]" in res.detail


def test_c6_a_rising_lag_series_prints_fails_for_non_increasing():
    """A lag that rises by more than the allowance (5 % or 0.05 ms) between neighbours
    prints [FAILS] next to 'non-increasing', naming the steps; nothing there reads [ok]."""
    lags = (0.0300, 0.0320, 0.0340, 0.0360, 0.0385)  # +6.7 %, +6.2 %, +5.9 %, +6.9 %
    rising = {k: {**GOOD_KO[k], "lag_s": v} for k, v in zip(GOOD_KO, lags, strict=True)}
    res = verdict("C6", evidence(*ko_sweep(rising)))
    assert res.holds is False
    part = next(p for p in res.detail.split("; ") if "non-increasing" in p)
    assert "30.00 32.00 34.00 36.00 38.50" in part and "[ok" not in part
    assert "[FAILS: 250->500 +2.00 ms, 500->750 +2.00 ms, 750->1000 +2.00 ms" in part


def test_c6_the_issues_rising_series_fails_and_says_why():
    """The issue's series (36.10 ... 42.02, each step below 5 %) passes the neighbour test
    as the claim words it, and the line says so: the steps against the trend are named as
    admitted by the allowance; the claim fails on lag(250) - lag(1500) >= 1 ms."""
    lags = (0.03610, 0.03784, 0.03973, 0.04092, 0.04202)
    rising = {k: {**GOOD_KO[k], "lag_s": v} for k, v in zip(GOOD_KO, lags, strict=True)}
    res = verdict("C6", evidence(*ko_sweep(rising)))
    assert res.holds is False
    part = next(p for p in res.detail.split("; ") if "non-increasing" in p)
    assert "[ok, within the allowance: 250->500 +1.74 ms, 500->750 +1.89 ms" in part
    assert "lag(250) - lag(1500) = -5.92 ms >= 1.00 ms [FAILS]" in res.detail


def test_c7():
    assert verdict("C7", evidence(*ko_sweep(GOOD_KO))).holds is True
    ringing = {**GOOD_KO, 1500: {"overshoot_pct": 3.0, "oscillates": 1.0, "band_exits": 4.0}}
    assert verdict("C7", evidence(*ko_sweep(ringing))).holds is True
    calm = {**GOOD_KO, 1500: {"overshoot_pct": 3.0, "oscillates": 0.0, "band_exits": 2.0}}
    assert verdict("C7", evidence(*ko_sweep(calm))).holds is False
    # the lowest k_o >= 1500 decides, not a larger one
    with_2000 = {**calm, 2000: {"overshoot_pct": 20.0, "oscillates": 1.0, "band_exits": 9.0}}
    res = verdict("C7", evidence(*ko_sweep(with_2000)))
    assert res.holds is False and "overshoot_pct@1500" in res.numbers
    nominal_overshoots = {**GOOD_KO, 750: {"overshoot_pct": 2.5}}
    assert verdict("C7", evidence(*ko_sweep(nominal_overshoots))).holds is False
    unstable = ko_sweep(GOOD_KO)[:-1] + [
        rec("ko", "k1500", params={cl.KO_KEY: 1500.0}, status="unstable: diverged")
    ]
    assert verdict("C7", evidence(*unstable)).holds is None
    assert verdict("C7", evidence(*ko_sweep({750: {}, 1000: {}}))).holds is None


def test_c7_or_names_its_branch():
    """The issue's example: 'overshoot 1.21 % > 5.0 % ... [ok]' printed the verdict of the
    other branch next to the overshoot. Each branch prints its own, and which one held."""
    ringing = {**GOOD_KO, 1500: {"overshoot_pct": 1.21, "oscillates": 1.0, "band_exits": 87.0}}
    res = verdict("C7", evidence(*ko_sweep(ringing)))
    assert res.holds is True
    assert "overshoot 1.21 % > 5 % [FAILS]" in res.detail
    assert "oscillates = 1) [ok]: the oscillates branch holds [ok]" in res.detail
    res = verdict("C7", evidence(*ko_sweep(GOOD_KO)))  # 6 % overshoot, no oscillation
    assert "overshoot 6.00 % > 5 % [ok]" in res.detail
    assert "the overshoot branch holds" in res.detail
    both = {**GOOD_KO, 1500: {"overshoot_pct": 9.0, "oscillates": 1.0, "band_exits": 5.0}}
    assert "both branches hold" in verdict("C7", evidence(*ko_sweep(both))).detail
    calm = {**GOOD_KO, 1500: {"overshoot_pct": 3.0}}
    assert "neither branch holds [FAILS]" in verdict("C7", evidence(*ko_sweep(calm))).detail


def test_c7_prints_a_run_verdict_that_is_not_ok():
    cyc = ko_sweep(GOOD_KO)[:-1] + [
        rec("ko", "k1500", params={cl.KO_KEY: 1500.0}, verdict="limit_cycle", overshoot_pct=6.0)
    ]
    assert "at 1500 (run verdict: limit_cycle)" in verdict("C7", evidence(*cyc)).detail


# --- C8..C11: beta_e and Cv ---


def scaled(group: str, key: str, f: float, base: float, **m: float) -> RunRecord:
    return rec(group, f"{group}{f:g}", params={key: f * base}, given={key: {"scale": f}}, **m)


def beta(f: float, **m: float) -> RunRecord:
    return scaled("beta_e", cl.BETA_KEY, f, 850e6, **m)


def cv(f: float, **m: float) -> RunRecord:
    return scaled("cv", cl.CV_KEY, f, 2.75e-6, **m)


GOOD_BETA = {
    0.75: {"overshoot_pct": 3.0, "lag_s": 0.001, "peak_current_mA": 31.0},
    0.84: {"overshoot_pct": 1.0, "max_error_N": 100.0},
    1.0: {},
    1.25: {"lag_s": 0.006, "overshoot_pct": 1.2},  # 4 ms from nominal <= 4.39 ms
    1.5: {"lag_s": 0.007},
}


def beta_grid(values: dict[float, dict]) -> list[RunRecord]:
    return [beta(f, **m) for f, m in values.items()]


def test_c8():
    assert verdict("C8", evidence(*beta_grid(GOOD_BETA))).holds is True
    weak = {**GOOD_BETA, 0.75: {**GOOD_BETA[0.75], "peak_current_mA": 29.0}}  # < 1.5 x 20
    res = verdict("C8", evidence(*beta_grid(weak)))
    assert res.holds is False and res.numbers["nominal_peak_current_mA"] == 20.0
    slow = {**GOOD_BETA, 0.75: {**GOOD_BETA[0.75], "lag_s": 0.002}}  # not below nominal
    res = verdict("C8", evidence(*beta_grid(slow)))
    assert res.holds is False and "lag 2.00 ms < nominal 2.00 ms [FAILS]" in res.detail
    gentle = {**GOOD_BETA, 0.75: {**GOOD_BETA[0.75], "overshoot_pct": 2.0}}
    assert verdict("C8", evidence(*beta_grid(gentle))).holds is False
    assert verdict("C8", evidence(*beta_grid({1.0: {}, 1.25: {}}))).holds is None


def test_c8_factor_from_absolute_values():
    """Without a stored scale the factor is value / the nominal run's value."""
    nominal = rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"})
    low = rec("beta_e", "b", params={cl.BETA_KEY: 0.75 * 900e6}, **GOOD_BETA[0.75])
    ev = evidence(nominal, low)
    cases = dict(ev.cases)
    cases["nlc"] = CaseInfo(STEP, TABLE_A1_PORTS, values={cl.BETA_KEY: 900e6})
    assert verdict("C8", Evidence(ev.groups, cases)).holds is True
    # against Table A.1's 850 MPa the same run is x 0.794: not in the grid
    assert verdict("C8", ev).holds is None


def test_c9():
    res = verdict("C9", evidence(*beta_grid(GOOD_BETA)))
    assert res.holds is True and "(10 % of the reference's rise 43.90 ms)" in res.detail
    far = {**GOOD_BETA, 1.25: {"lag_s": 0.0065, "overshoot_pct": 1.2}}  # 4.5 ms > 4.39 ms
    assert verdict("C9", evidence(*beta_grid(far))).holds is False
    ahead = {**GOOD_BETA, 1.25: {"lag_s": -0.0025, "overshoot_pct": 1.2}}  # 4.5 ms ahead
    assert verdict("C9", evidence(*beta_grid(ahead))).holds is False
    peaky = {**GOOD_BETA, 1.25: {"lag_s": 0.006, "overshoot_pct": 1.6}}  # > 0.5 + 1
    assert verdict("C9", evidence(*beta_grid(peaky))).holds is False
    quick = {**GOOD_BETA, 1.5: {"lag_s": 0.0019}}
    assert verdict("C9", evidence(*beta_grid(quick))).holds is False
    no_15 = {k: v for k, v in GOOD_BETA.items() if k != 1.5}
    assert verdict("C9", evidence(*beta_grid(no_15))).holds is None


def test_c9_tolerance_from_the_stored_reference_rise():
    """10 % of the nominal run's ref_rise_time_s: 4.5 ms is outside at 43.9 ms, inside at
    a 50 ms reference rise (5 ms)."""
    far = {**GOOD_BETA, 1.25: {"lag_s": 0.0065, "overshoot_pct": 1.2}}
    recs = beta_grid(far)
    assert verdict("C9", evidence(*recs)).holds is False
    slow_ref = {**far, 1.0: {"ref_rise_time_s": 0.050}}
    res = verdict("C9", evidence(*beta_grid(slow_ref)))
    assert res.holds is True and res.numbers["ref_rise_s"] == 0.050


GOOD_CV = {
    0.84: {"overshoot_pct": 2.5, "max_error_N": 120.0},
    1.0: {},
    1.25: {"lag_s": 0.008, "overshoot_pct": 0.9},  # 6 ms from nominal <= 6.585 ms
}


def cv_grid(values: dict[float, dict]) -> list[RunRecord]:
    return [cv(f, **m) for f, m in values.items()]


def test_c10():
    assert verdict("C10", evidence(*cv_grid(GOOD_CV))).holds is True
    gentle = {**GOOD_CV, 0.84: {"overshoot_pct": 1.5}}
    assert verdict("C10", evidence(*cv_grid(gentle))).holds is False
    slow = {**GOOD_CV, 1.25: {"lag_s": 0.0087, "overshoot_pct": 0.9}}  # 6.7 ms > 6.585 ms
    assert verdict("C10", evidence(*cv_grid(slow))).holds is False
    peaky = {**GOOD_CV, 1.25: {"lag_s": 0.008, "overshoot_pct": 1.6}}
    assert verdict("C10", evidence(*cv_grid(peaky))).holds is False
    assert verdict("C10", evidence(*cv_grid({1.0: {}, 1.25: {}}))).holds is None


def test_c11():
    ev = evidence(*cv_grid(GOOD_CV), *beta_grid(GOOD_BETA))
    res = verdict("C11", ev)
    assert res.holds is True and res.numbers["Cvx0.84_max_error_N"] == 120.0
    touchy = {**GOOD_BETA, 0.84: {"overshoot_pct": 3.0, "max_error_N": 100.0}}
    assert verdict("C11", evidence(*cv_grid(GOOD_CV), *beta_grid(touchy))).holds is False
    wild = {**GOOD_BETA, 0.84: {"overshoot_pct": 1.0, "max_error_N": 130.0}}
    res = verdict("C11", evidence(*cv_grid(GOOD_CV), *beta_grid(wild)))
    assert res.holds is False and "130.0 N [FAILS]" in res.detail
    # the beta_e grid must include 0.84: no interpolation
    coarse = {k: v for k, v in GOOD_BETA.items() if k != 0.84}
    res = verdict("C11", evidence(*cv_grid(GOOD_CV), *beta_grid(coarse)))
    assert res.holds is None and "beta_e x 0.84" in res.detail


# --- C12: C_L ---


def cl_grid(points: dict[float, dict]) -> list[RunRecord]:
    """C_L in cm^3/(s MPa) -> metrics."""
    return [rec("cl", f"cl{v:g}", params={cl.CL_KEY: v * 1e-12}, **m) for v, m in points.items()]


GOOD_CL = {
    -0.5: {"steady_state_error_N": -60.0},
    0.0: {"steady_state_error_N": -30.0},
    0.5: {"steady_state_error_N": 3.0},
    1.0: {"steady_state_error_N": 33.0, "peak_current_mA": 21.5},
}


def test_c12():
    assert verdict("C12", evidence(*cl_grid(GOOD_CL))).holds is True
    kinked = {**GOOD_CL, 0.0: {"steady_state_error_N": -70.0}}
    assert verdict("C12", evidence(*cl_grid(kinked))).holds is False
    offset = {**GOOD_CL, 0.5: {"steady_state_error_N": 16.0}}  # 0.53 % of the step
    assert verdict("C12", evidence(*cl_grid(offset))).holds is False
    hungry = {**GOOD_CL, 1.0: {"steady_state_error_N": 33.0, "peak_current_mA": 22.5}}
    assert verdict("C12", evidence(*cl_grid(hungry))).holds is False


def test_c12_needs_the_grid_it_names():
    no_negative = {k: v for k, v in GOOD_CL.items() if k >= 0}
    res = verdict("C12", evidence(*cl_grid(no_negative)))
    assert res.holds is None and "negative" in res.detail
    no_200 = {k: v for k, v in GOOD_CL.items() if k < 1.0}
    assert verdict("C12", evidence(*cl_grid(no_200))).holds is None
    no_nominal = {k: v for k, v in GOOD_CL.items() if k != 0.5}
    assert verdict("C12", evidence(*cl_grid(no_nominal))).holds is None


# --- C13: valve ports ---


def ports_group(per: dict, eq: dict) -> list[RunRecord]:
    def params(p: tuple) -> dict:
        return dict(zip(cl.PORT_KEYS, p, strict=True))

    return [
        rec("ports", "per", params=params(TABLE_A1_PORTS), **per),
        rec("ports", "eq", params=params(EQUAL_PORTS), **eq),
    ]


ASYM = {"overshoot_pct": 0.5, "overshoot_pct_down": 0.2}  # 0.3 points
SYM = {"overshoot_pct": 0.50, "overshoot_pct_down": 0.49}  # 0.01 points


def test_c13_with_default_tolerance():
    res = verdict("C13", evidence(*ports_group(ASYM, SYM)))
    assert res.holds is True and res.numbers["tol_overshoot_pts"] == cl.C13_OVERSHOOT_TOL
    assert "the overshoot branch holds [ok]" in res.detail
    assert verdict("C13", evidence(*ports_group(SYM, SYM))).holds is False  # no asymmetry
    assert verdict("C13", evidence(*ports_group(ASYM, ASYM))).holds is False  # does not vanish
    lag_asym = {"lag_s": 0.0020, "lag_s_down": 0.0022}  # 0.2 ms > 0.1 ms
    res = verdict("C13", evidence(*ports_group(lag_asym, SYM)))
    assert res.holds is True and "the lag branch holds" in res.detail
    lag_stays = {**SYM, "lag_s": 0.0020, "lag_s_down": 0.0022}
    res = verdict("C13", evidence(*ports_group(ASYM, lag_stays)))
    assert res.holds is False and "0.2000 ms <= tol [FAILS]" in res.detail


def test_c13_ports_equal_group_and_nominal():
    nominal = rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"}, **ASYM)
    eq = rec("ports_equal", "eq", **SYM)
    assert verdict("C13", evidence(nominal, eq)).holds is True
    # a nominal run whose rig has equal ports cannot be the per-port run
    res = verdict("C13", evidence(nominal, eq, ports={"nlc": EQUAL_PORTS}))
    assert res.holds is None
    assert verdict("C13", evidence(nominal)).holds is None  # no equal-port run


def test_c13_tolerance_from_an_integrator_check():
    per, eq = ports_group(ASYM, SYM)
    # the reference integrator moves the overshoot by 0.4 points: 0.3 is within that
    ref = rec(
        "integrator_check",
        "ref",
        params={"sim.integrator": "reference"},
        overshoot_pct=0.9,
        overshoot_pct_down=0.2,
    )
    rk4 = rec("integrator_check", "rk4", params={"sim.integrator": "rk4"}, **ASYM)
    res = verdict("C13", evidence(per, eq, ref, rk4))
    assert res.holds is False
    assert res.numbers["tol_overshoot_pts"] == pytest.approx(0.4)
    assert "integrator_check" in res.numbers["tolerance"]
    # agreement to the last digit: the tolerance is the floor
    same = rec("integrator_check", "ref", params={"sim.integrator": "reference"}, **ASYM)
    res = verdict("C13", evidence(per, eq, same, rk4))
    assert res.numbers["tol_overshoot_pts"] == cl.C13_OVERSHOOT_FLOOR
    assert res.numbers["tol_lag_s"] == cl.C13_LAG_FLOOR
    assert "floored at" in res.detail
    # a reference run found through the case info (the group sets it, does not vary it)
    via_case = rec("integrator_check", "ref2", overshoot_pct=0.9, overshoot_pct_down=0.2)
    nominal = rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"}, **ASYM)
    ev = evidence(per, eq, via_case, nominal, integrators={"ref2": "reference"})
    assert verdict("C13", ev).numbers["tol_overshoot_pts"] == pytest.approx(0.4)


# --- C14: the PID's integral gain ---

TUNED_KI = 7.7e-4  # [A/(N s)]


def low_ki(**m: float) -> RunRecord:
    f = cl.C14_KI_FACTOR
    return rec(
        "pid_ki",
        "pidki",
        "pid",
        {cl.KI_KEY: f * TUNED_KI},
        {cl.KI_KEY: {"scale": f}},
        **{"overshoot_pct": 1.0, "steady_state_error_N": 30.0, **m},
    )


def test_c14():
    recs = [*comparison(pid=GOOD_PID), low_ki()]
    res = verdict("C14", evidence(*recs))
    assert res.holds is True and res.numbers["low_ki_ss_error_N"] == 30.0
    peaky = verdict("C14", evidence(*comparison(pid=GOOD_PID), low_ki(overshoot_pct=4.5)))
    assert peaky.holds is False and "overshoot 4.50 % < tuned PID 4.00 % [FAILS]" in peaky.detail
    exact = verdict("C14", evidence(*comparison(pid=GOOD_PID), low_ki(steady_state_error_N=-15)))
    assert exact.holds is False  # |-15| is not > |15|
    assert verdict("C14", evidence(*comparison(pid=GOOD_PID))).holds is None  # no such run


def test_c14_finds_the_run_by_its_factor_not_its_label():
    tuned = rec("comparison", "pid", "pid", {"controller.kind": "pid"}, **GOOD_PID)
    other = rec("pid_ki", "x", "pid", {cl.KI_KEY: 0.5 * TUNED_KI}, {cl.KI_KEY: {"scale": 0.5}})
    res = verdict("C14", evidence(tuned, other))
    assert res.holds is None and "Ki x 0.25" in res.detail
    # without a stored scale: Ki / the tuned PID's Ki from its case values
    plain = rec("pid_ki", "y", "pid", {cl.KI_KEY: 0.25 * TUNED_KI}, overshoot_pct=1.0,
                steady_state_error_N=30.0)  # fmt: skip
    ev = evidence(tuned, plain)
    cases = dict(ev.cases)
    cases["pid"] = CaseInfo(STEP, values={cl.KI_KEY: TUNED_KI, "controller.Kp": 2e-6})
    cases["y"] = CaseInfo(STEP, values={cl.KI_KEY: 0.25 * TUNED_KI, "controller.Kp": 2e-6})
    assert verdict("C14", Evidence(ev.groups, cases)).holds is True
    # all else must be equal: a different Kp is not the run C14 speaks of
    cases["y"] = CaseInfo(STEP, values={cl.KI_KEY: 0.25 * TUNED_KI, "controller.Kp": 3e-6})
    res = verdict("C14", Evidence(ev.groups, cases))
    assert res.holds is None and "controller.Kp" in res.detail


# --- the onset gain: a result printed beside C7 and C8 ---


@dataclass(frozen=True)
class FakeOnset:
    k_onset: float = 1234.0
    k_lo: float = 1225.0
    k_hi: float = 1237.0
    criterion: str = "overshoot > 2 % or oscillates"
    n_runs: int = 9


def test_onset_attached_to_c7_and_c8_only_and_printed():
    from ehbench.report import tables

    ev = evidence(*ko_sweep(GOOD_KO), *beta_grid(GOOD_BETA))
    plain = cl.evaluate_claims(ev)
    with_onset = cl.evaluate_claims(ev, {"": FakeOnset(), "_alt": FakeOnset(k_onset=2.0)})
    assert [r.holds for r in plain] == [r.holds for r in with_onset]  # not part of a verdict
    assert {r.id for r in with_onset if r.onset is not None} == {"C7", "C8"}
    assert all(r.onset.k_onset == 1234.0 for r in with_onset if r.onset is not None)
    rows = {r[0]: r[4] for r in tables.claim_rows(with_onset)}
    assert "k_onset = 1234 1/s (k_onset / 750 = 1.645" in rows["C7"]
    assert "k_onset = 1234 1/s" in rows["C8"] and "k_onset" not in rows["C6"]
    assert "exactly k_o = 1000 1/s with feed-forward 1/0.75" in rows["C8"]
    assert "k_onset < 1000 1/s" in rows["C8"]
    rows = {r[0]: r[4] for r in tables.claim_rows(plain)}
    assert "k_onset =" not in rows["C7"] + rows["C8"]
    assert "exactly k_o = 1000 1/s" in rows["C8"]  # the equivalence is stated regardless
    other = cl.evaluate_claims(Evidence(ev.groups, ev.cases, "@x"), {"": FakeOnset()})
    assert all(r.onset is None for r in other)  # another set's onset is not this one's


# --- sets, counts and the text of CLAIMS.md ---


def test_sets_plain_and_alt():
    recs = comparison(pid=GOOD_PID, lsfi=GOOD_LSFI)
    alt = [
        rec(r.study + "_alt", r.run_id + "a", r.controller, r.params, overshoot_pct=2.5)
        for r in recs
    ]
    sets = cl.split_sets(recs + alt, {r.run_id: CaseInfo(STEP) for r in recs + alt})
    assert list(sets) == ["", "_alt"]
    plain = {r.id: r.holds for r in cl.evaluate_claims(sets[""])}
    other = {r.id: r.holds for r in cl.evaluate_claims(sets["_alt"])}
    assert plain["C1"] is True and other["C1"] is False
    assert plain["C6"] is None  # no ko group
    c = cl.counts(cl.evaluate_claims(sets["_alt"]))
    assert sum(c.values()) == len(cl.CLAIMS) == 14


def test_no_claim_groups_no_sets():
    assert cl.split_sets([rec("other", "x")]) == {}


def test_claim_texts_are_those_of_claims_md():
    """The project's own table of the claims (docs/claims.md) and the code say the same."""
    rows = re.findall(
        r"^\| (C\d+) \| ([^|]+) \| (.+?) \| (.+?) \|$", CLAIMS_MD.read_text(), re.MULTILINE
    )
    assert len(rows) == len(cl.CLAIMS)
    for (cid, fig, claim, measured), spec in zip(rows, cl.CLAIMS, strict=True):
        assert (spec.id, spec.figure, spec.claim, spec.measured) == (
            cid,
            fig.strip(),
            claim,
            measured,
        )


# --- rig-variant claim sets (<group>@<variant>) and the calibration matrix ---


@pytest.mark.parametrize(
    ("name", "parsed"),
    [
        ("ko", ("ko", "")),
        ("ko_alt", ("ko", "_alt")),
        ("cv@spool_160Hz", ("cv", "@spool_160Hz")),
        ("ko_alt@Ks_3MN", ("ko", "_alt@Ks_3MN")),
        ("ports_equal@x", ("ports_equal", "@x")),
        ("ports_equal_alt@x", ("ports_equal", "_alt@x")),
        ("integrator_check@delay_0.5", ("integrator_check", "@delay_0.5")),
        ("ko@", None),  # an empty variant name is no set
        ("other@x", None),
        ("kox@x", None),
        ("ko_alt_alt", None),
        ("ko_x@y", None),
    ],
)
def test_parse_set_names(name, parsed):
    assert cl.parse_set(name) == parsed


def _variant(suffix: str, nlc_overshoot: float) -> list[RunRecord]:
    """A comparison and a ko group of one claim set, the NLC overshoot given."""
    recs = comparison(nlc={"overshoot_pct": nlc_overshoot}, pid=GOOD_PID, lsfi=GOOD_LSFI)
    out = [
        rec(r.study + suffix, r.run_id + suffix, r.controller, r.params, **_metrics(r))
        for r in recs
    ]
    out += [rec(f"ko{suffix}", f"ko{k:g}{suffix}", params={cl.KO_KEY: k}) for k in cl.C6_KO_GRID]
    return out


def _metrics(r: RunRecord) -> dict[str, float]:
    return {k: v for k, v in r.metrics.items() if math.isfinite(v)}


def test_sets_of_two_variants_each_evaluated():
    plain = _variant("", 0.5)
    a, b = _variant("@stiff", 0.5), _variant("@soft", 13.0)
    b_alt = _variant("_alt@soft", 0.5)
    recs = plain + a + b + b_alt + [rec("other@soft", "o")]
    sets = cl.split_sets(recs, {r.run_id: CaseInfo(STEP) for r in recs})
    # plain first, then the variant sets in the order they appear; 'other@soft' is no set
    assert list(sets) == ["", "@stiff", "@soft", "_alt@soft"]
    for suffix, ev in sets.items():
        assert ev.suffix == suffix
        assert set(ev.groups) == {"comparison", "ko"}  # names without the suffix
        assert all(r.study.endswith(suffix) for g in ev.groups.values() for r in g)
        assert len(ev.groups["ko"]) == len(cl.C6_KO_GRID)
    verdicts = {s: {r.id: r.holds for r in cl.evaluate_claims(ev)} for s, ev in sets.items()}
    assert verdicts["@stiff"]["C1"] is True and verdicts["_alt@soft"]["C1"] is True
    assert verdicts["@soft"]["C1"] is False  # 13 % overshoot in that variant only
    assert verdicts["@soft"]["C2"] is False  # PID 4 % is not NLC 13 % + 3
    # a missing group is named with the set's suffix
    c8 = next(r for r in cl.evaluate_claims(sets["@soft"]) if r.id == "C8")
    assert c8.holds is None and "beta_e@soft" in c8.detail


def test_calibration_matrix_rows_and_totals():
    from ehbench.report import html, tables

    recs = _variant("", 0.5) + _variant("@stiff", 0.5) + _variant("@soft", 13.0)
    sets = cl.split_sets(recs, {r.run_id: CaseInfo(STEP) for r in recs})
    results = {s: cl.evaluate_claims(ev) for s, ev in sets.items()}
    assert tables.has_variants(results)
    assert not tables.has_variants({"": results[""], "_alt": results["@stiff"]})
    header = tables.calibration_header(results)
    assert header == ("claim set", *[c.id for c in cl.CLAIMS], "holds")
    rows = tables.calibration_rows(results)
    assert [r[0] for r in rows] == ["(no suffix)", "@stiff", "@soft"]
    by = {r[0]: dict(zip(header, r, strict=True)) for r in rows}
    assert by["@stiff"]["C1"] == "holds" and by["@soft"]["C1"] == "fails"
    assert by["@soft"]["C8"] == "undecided"
    n_stiff = cl.counts(results["@stiff"])["holds"]
    assert by["@stiff"]["holds"] == f"{n_stiff} of 14"
    totals = dict(zip(header, tables.calibration_totals(results), strict=True))
    assert totals["C1"] == "2 of 3" and totals["C8"] == "0 of 3"
    md = tables.claims_markdown(results, "x.h5")
    assert tables.CALIBRATION_TITLE in md and "| @soft | fails |" in md
    assert tables.CALIBRATION_TITLE not in tables.claims_markdown({"": results[""]}, "x.h5")
    page = html._claims(results)
    assert 'class="matrix"' in page and page.count("<details") == 2  # one per variant set
    assert '<td class="fails" title="NLC' in page


def test_plan_skips_generic_figures_of_variant_claim_groups(tmp_path):
    from ehbench.report import build

    recs = (
        _variant("@stiff", 0.5)
        + [rec("integrator_check@stiff", "ic", params={"sim.integrator": "rk4"})]
        + [rec("sweep@stiff", "s")]
    )
    sets = cl.split_sets(recs, {r.run_id: CaseInfo(STEP) for r in recs})
    items, _ = build.plan(None, recs, sets, tmp_path)  # nothing is drawn here
    whats = {i.what: i.claim_set for i in items}
    assert not any(w.startswith(("group comparison@", "group ko@")) for w in whats)
    assert whats["group integrator_check@stiff (1 runs)"] == "@stiff"
    assert whats["group sweep@stiff (1 runs)"] == ""  # no claim group: not in a set
    assert {s for w, s in whats.items() if w.startswith("Fig")} == {"@stiff"}


@pytest.mark.parametrize(
    "reference",
    [
        {"kind": "blocks", "levels": [500.0, 3500.0, 1000.0], "times": [0.1, 0.6], "T": 0.02},
        {"kind": "smooth_step", "F0": 500.0, "F1": 3500.0, "t0": 0.1, "T": 0.02},
        {"kind": "tanh", "A_F": -1500.0, "offset": 2000.0, "t0": 0.1, "T": 0.02},  # Eq 39
    ],
)
def test_report_and_history_judge_with_the_same_step_size(monkeypatch, reference):
    """CaseInfo.from_case takes the step size from the reference's "apply" event, for any
    kind of reference: the report and the nightly history count the same claims."""
    from ehbench import store
    from ehbench.analysis import history
    from ehbench.report import build, tables

    case = {
        "reference": reference,
        "sim": {"duration": 1.0, "integrator": "rk4"},
        "rig": {"valve": {f"Cv{j}": v for j, v in enumerate(TABLE_A1_PORTS, 1)}},
        "controller": {"kind": "nlc", "k_o": 750.0},
    }
    info = CaseInfo.from_case(case)
    assert info.step_N == STEP and info.ports == TABLE_A1_PORTS
    recs = _variant("", 0.5)
    monkeypatch.setattr(store, "read_table", lambda _path: recs)
    monkeypatch.setattr(store, "read_case", lambda _path, _rid: case)
    nightly = history.claims_counts(Path("x.h5"))
    infos, _, report = build.judge(recs, lambda _rid: case)
    assert {i.step_N for i in infos.values()} == {STEP}
    assert nightly == cl.counts(report[""])
    c2 = next(r for r in report[""] if r.id == "C2")
    assert c2.holds is not None  # the PID's steady-state error is judged in % of the step
    steps = {rid: i.step_N for rid, i in infos.items()}
    pid = next(r for r in recs if r.controller == "pid")
    row = tables.metric_tables([pid], steps)[0].rows[0]
    e_ss = 100 * pid.metrics["steady_state_error_N"] / STEP
    assert row[2 + [c.key for c in tables.METRIC_COLUMNS].index("ss_error_pct")] == f"{e_ss:+.3f}"
