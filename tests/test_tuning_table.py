"""The PID family table of the report (ehbench.report.tuning_table) on hand-made records:
the margins, C2, C3 and C14 are judged from the stored numbers, and each can fail."""

import dataclasses

from ehbench.report.tuning_table import HEADER, family_table
from ehbench.store import RunRecord

STEP = 3000.0


def _rec(study, pos, controller="pid", status="ok", **metrics):
    base = {"overshoot_pct": 0.0, "lag_s": 1e-3, "rise_time_s": 0.04, "max_travel_mm": 0.6,
            "peak_current_mA": 1.6, "steady_state_error_N": 0.1, "settling_time_s": 0.04,
            "oscillation_count": 0.0, "oscillation_count_down": 0.0}  # fmt: skip
    base.update(metrics)
    params = {"controller.Kp": 2e-6, "controller.Ki": 1e-4, "controller.Kd": 0.0}
    return RunRecord(f"{study}-{pos}-{controller}", study, pos, "x", controller, params, {},
                     status, "", base)  # fmt: skip


def _records(**nominal):
    comp = [_rec("comparison", 0, "nlc", overshoot_pct=0.01, max_travel_mm=0.60,
                 peak_current_mA=1.70, settling_time_s=0.035),
            _rec("comparison", 2, "lsfi", max_travel_mm=0.60, peak_current_mA=1.50)]  # fmt: skip
    group = [
        _rec("pid_rules.simc", 0, **{"overshoot_pct": 3.9, "max_travel_mm": 0.62,
                                     "peak_current_mA": 1.8, **nominal}),
        _rec("pid_rules.simc", 1, oscillation_count=0.0),
        _rec("pid_rules.simc", 2, oscillation_count_down=3.0),
        _rec("pid_rules.simc", 3, overshoot_pct=0.4, steady_state_error_N=0.8),
    ]  # fmt: skip
    return comp + group


def _row(records):
    t = family_table(records, {r.run_id: STEP for r in records})
    assert t is not None and len(t.rows) == 1
    return dict(zip(HEADER, t.rows[0], strict=True))


def test_the_table_judges_margins_and_claims_from_the_stored_runs():
    row = _row(_records())
    assert row["rule"] == "simc"
    assert row["gains x 2"].startswith("holds")
    assert row["+1 sample delay"].startswith("fails")  # 3 sign changes on the removal
    assert row["C2"] == "holds" and row["C3"] == "holds" and row["C5"] == "holds"
    assert row["C14 (Ki x 0.25: overshoot, e_ss)"].startswith("holds (0.40 %")
    assert row["Kp [mA/kN]"] == "2"


def test_each_verdict_can_fail():
    row = _row(_records(overshoot_pct=2.9))  # not 3 points above the NLC
    assert row["C2"] == "fails"
    row = _row(_records(peak_current_mA=1.65))  # below the NLC's 1.70
    assert row["C3"] == "fails" and row["C5"] == "fails"
    recs = _records()
    recs[-1] = dataclasses.replace(recs[-1], metrics={**recs[-1].metrics, "overshoot_pct": 5.0})
    assert _row(recs)["C14 (Ki x 0.25: overshoot, e_ss)"].startswith("fails")
    recs[-3] = dataclasses.replace(recs[-3], status="unstable: non-finite state")
    assert _row(recs)["gains x 2"].startswith("fails")


def test_no_pid_rules_group_no_table():
    assert family_table([_rec("comparison", 0, "nlc")], {}) is None
