"""The claims of CLAIMS.md on synthetic records with known answers: each claim holds on one
set of numbers, fails on another (the failing one fails), and is undecided (None) when the
data it needs are missing."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from ehbench.analysis import claims as cl
from ehbench.analysis.claims import CaseInfo, Evidence
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import RunRecord

STEP = 3000.0  # [N]
TABLE_A1_PORTS = (2.80e-6, 2.73e-6, 2.77e-6, 2.70e-6)
EQUAL_PORTS = (2.75e-6,) * 4
NOMINAL = {
    "overshoot_pct": 0.5,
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
    **metrics: float,
) -> RunRecord:
    """A record with the nominal metrics, overridden by ``metrics``; NaN for the rest."""
    m = dict.fromkeys(ALL_METRIC_KEYS, math.nan)
    if status == "ok":
        m.update(NOMINAL)
    m.update(metrics)
    return RunRecord(
        run_id, study, 0, f"{study}: {run_id}", controller, params or {}, given or {}, status, "", m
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
    "rise_time_s": 0.051,
    "settling_time_s": 0.040,
    "max_travel_mm": 2.01,
    "peak_current_mA": 15.0,
}


# --- C1..C5: the comparison ---


def test_c1_holds_fails_and_undecided():
    assert verdict("C1", evidence(*comparison())).holds is True
    bad = verdict("C1", evidence(*comparison(nlc={"overshoot_pct": 2.5})))
    assert bad.holds is False and bad.numbers["nlc_overshoot_pct"] == 2.5
    assert verdict("C1", evidence(rec("cv", "x"))).holds is None
    # the nominal falls back to ko at 750 when there is no comparison
    ko = rec("ko", "k750", params={cl.KO_KEY: 750.0}, overshoot_pct=3.0)
    assert verdict("C1", evidence(ko)).holds is False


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
    assert verdict("C4", evidence(*comparison(lsfi=GOOD_LSFI))).holds is True
    fast = {**GOOD_LSFI, "rise_time_s": 0.049}  # < 1.25 x 0.040
    assert verdict("C4", evidence(*comparison(lsfi=fast))).holds is False
    far = {**GOOD_LSFI, "max_travel_mm": 2.03}  # > 1.01 x 2.0
    assert verdict("C4", evidence(*comparison(lsfi=far))).holds is False
    # an LSFI that never settles is slower than any settling time
    never = {**GOOD_LSFI, "settling_time_s": math.nan}
    res = verdict("C4", evidence(*comparison(lsfi=never)))
    assert res.holds is True and res.numbers["lsfi_settling_s"] == math.inf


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
    250: {"rise_time_s": 0.060, "peak_current_mA": 12.0},
    500: {"rise_time_s": 0.050, "peak_current_mA": 16.0},
    750: {"rise_time_s": 0.040, "peak_current_mA": 20.0},
    1000: {"rise_time_s": 0.041, "peak_current_mA": 19.5},  # within the 5 % allowance
    1500: {"rise_time_s": 0.035, "peak_current_mA": 26.0, "overshoot_pct": 6.0},
}


def test_c6():
    assert verdict("C6", evidence(*ko_sweep(GOOD_KO))).holds is True
    rising = {**GOOD_KO, 1000: {"rise_time_s": 0.0425, "peak_current_mA": 21.0}}  # +6.25 %
    assert verdict("C6", evidence(*ko_sweep(rising))).holds is False
    flat = {k: {**v, "rise_time_s": 0.040} for k, v in GOOD_KO.items()}  # rise(250) < 1.1 x
    assert verdict("C6", evidence(*ko_sweep(flat))).holds is False
    falling_current = {**GOOD_KO, 1500: {"rise_time_s": 0.035, "peak_current_mA": 18.0}}
    assert verdict("C6", evidence(*ko_sweep(falling_current))).holds is False
    missing = {k: v for k, v in GOOD_KO.items() if k != 250}
    res = verdict("C6", evidence(*ko_sweep(missing)))
    assert res.holds is None and "250" in res.detail


def test_c7():
    assert verdict("C7", evidence(*ko_sweep(GOOD_KO))).holds is True
    ringing = {**GOOD_KO, 1500: {"overshoot_pct": 3.0, "oscillation_count": 3.0}}
    assert verdict("C7", evidence(*ko_sweep(ringing))).holds is True
    calm = {**GOOD_KO, 1500: {"overshoot_pct": 3.0, "oscillation_count": 2.0}}
    assert verdict("C7", evidence(*ko_sweep(calm))).holds is False
    # the lowest k_o >= 1500 decides, not a larger one
    with_2000 = {**calm, 2000: {"overshoot_pct": 20.0, "oscillation_count": 9.0}}
    res = verdict("C7", evidence(*ko_sweep(with_2000)))
    assert res.holds is False and "overshoot_pct@1500" in res.numbers
    nominal_overshoots = {**GOOD_KO, 750: {"overshoot_pct": 2.5}}
    assert verdict("C7", evidence(*ko_sweep(nominal_overshoots))).holds is False
    unstable = ko_sweep(GOOD_KO)[:-1] + [
        rec("ko", "k1500", params={cl.KO_KEY: 1500.0}, status="unstable: diverged")
    ]
    assert verdict("C7", evidence(*unstable)).holds is None
    assert verdict("C7", evidence(*ko_sweep({750: {}, 1000: {}}))).holds is None


# --- C8..C11: beta_e and Cv ---


def scaled(group: str, key: str, f: float, base: float, **m: float) -> RunRecord:
    return rec(group, f"{group}{f:g}", params={key: f * base}, given={key: {"scale": f}}, **m)


def beta(f: float, **m: float) -> RunRecord:
    return scaled("beta_e", cl.BETA_KEY, f, 850e6, **m)


def cv(f: float, **m: float) -> RunRecord:
    return scaled("cv", cl.CV_KEY, f, 2.75e-6, **m)


GOOD_BETA = {
    0.75: {"overshoot_pct": 3.0, "rise_time_s": 0.035, "peak_current_mA": 31.0},
    0.84: {"overshoot_pct": 1.0},
    1.0: {},
    1.25: {"rise_time_s": 0.042, "overshoot_pct": 1.2},
    1.5: {"rise_time_s": 0.045},
}


def beta_grid(values: dict[float, dict]) -> list[RunRecord]:
    return [beta(f, **m) for f, m in values.items()]


def test_c8():
    assert verdict("C8", evidence(*beta_grid(GOOD_BETA))).holds is True
    weak = {**GOOD_BETA, 0.75: {**GOOD_BETA[0.75], "peak_current_mA": 29.0}}  # < 1.5 x 20
    res = verdict("C8", evidence(*beta_grid(weak)))
    assert res.holds is False and res.numbers["nominal_peak_current_mA"] == 20.0
    slow = {**GOOD_BETA, 0.75: {**GOOD_BETA[0.75], "rise_time_s": 0.041}}
    assert verdict("C8", evidence(*beta_grid(slow))).holds is False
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
    assert verdict("C9", evidence(*beta_grid(GOOD_BETA))).holds is True
    far = {**GOOD_BETA, 1.25: {"rise_time_s": 0.0445, "overshoot_pct": 1.2}}  # 11 %
    assert verdict("C9", evidence(*beta_grid(far))).holds is False
    peaky = {**GOOD_BETA, 1.25: {"rise_time_s": 0.042, "overshoot_pct": 1.6}}  # > 0.5 + 1
    assert verdict("C9", evidence(*beta_grid(peaky))).holds is False
    quick = {**GOOD_BETA, 1.5: {"rise_time_s": 0.039}}
    assert verdict("C9", evidence(*beta_grid(quick))).holds is False
    no_15 = {k: v for k, v in GOOD_BETA.items() if k != 1.5}
    assert verdict("C9", evidence(*beta_grid(no_15))).holds is None


GOOD_CV = {
    0.84: {"overshoot_pct": 2.5},
    1.0: {},
    1.25: {"rise_time_s": 0.045, "overshoot_pct": 0.9},
}


def cv_grid(values: dict[float, dict]) -> list[RunRecord]:
    return [cv(f, **m) for f, m in values.items()]


def test_c10():
    assert verdict("C10", evidence(*cv_grid(GOOD_CV))).holds is True
    gentle = {**GOOD_CV, 0.84: {"overshoot_pct": 1.5}}
    assert verdict("C10", evidence(*cv_grid(gentle))).holds is False
    slow = {**GOOD_CV, 1.25: {"rise_time_s": 0.047, "overshoot_pct": 0.9}}  # 17.5 %
    assert verdict("C10", evidence(*cv_grid(slow))).holds is False
    assert verdict("C10", evidence(*cv_grid({1.0: {}, 1.25: {}}))).holds is None


def test_c11_measured_and_interpolated():
    ev = evidence(*cv_grid(GOOD_CV), *beta_grid(GOOD_BETA))
    res = verdict("C11", ev)
    assert res.holds is True and res.numbers["beta_e_value"] == "measured"
    touchy = {**GOOD_BETA, 0.84: {"overshoot_pct": 3.0}}
    assert verdict("C11", evidence(*cv_grid(GOOD_CV), *beta_grid(touchy))).holds is False
    # no 0.84 in the beta_e grid: 3.0 + (0.5 - 3.0) (0.84 - 0.75)/0.25 = 2.1
    coarse = {k: v for k, v in GOOD_BETA.items() if k != 0.84}
    res = verdict("C11", evidence(*cv_grid(GOOD_CV), *beta_grid(coarse)))
    assert res.holds is True and "interpolated" in res.detail
    assert res.numbers["beta_ex0.84_overshoot_pct"] == pytest.approx(2.1)
    low_cv = {**GOOD_CV, 0.84: {"overshoot_pct": 2.0}}
    assert verdict("C11", evidence(*cv_grid(low_cv), *beta_grid(coarse))).holds is False
    unbracketed = {k: v for k, v in GOOD_BETA.items() if k >= 1.0}
    assert verdict("C11", evidence(*cv_grid(GOOD_CV), *beta_grid(unbracketed))).holds is None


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
    assert verdict("C13", evidence(*ports_group(SYM, SYM))).holds is False  # no asymmetry
    assert verdict("C13", evidence(*ports_group(ASYM, ASYM))).holds is False  # does not vanish
    rise_asym = {"rise_time_s": 0.0400, "rise_time_s_down": 0.0402}  # 0.2 ms > 0.1 ms
    assert verdict("C13", evidence(*ports_group(rise_asym, SYM))).holds is True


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
    assert res.numbers["tol_rise_s"] == cl.C13_RISE_FLOOR
    # a reference run found through the case info (the group sets it, does not vary it)
    via_case = rec("integrator_check", "ref2", overshoot_pct=0.9, overshoot_pct_down=0.2)
    nominal = rec("comparison", "nlc", "nlc", {"controller.kind": "nlc"}, **ASYM)
    ev = evidence(per, eq, via_case, nominal, integrators={"ref2": "reference"})
    assert verdict("C13", ev).numbers["tol_overshoot_pts"] == pytest.approx(0.4)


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
    assert sum(c.values()) == len(cl.CLAIMS) == 13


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
    assert by["@stiff"]["holds"] == f"{n_stiff} of 13"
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
