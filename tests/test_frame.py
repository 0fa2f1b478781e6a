"""Tidy data (ehbench.store.frame.to_frame): a row per listed run with every parameter of
its case (not just the varied one), the verdict and the metrics; units in column names;
strings as str; values equal to the stored case's."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ehbench.store import read_case, read_table
from ehbench.store.frame import case_units, to_frame, unit_suffix

OLD = Path(__file__).resolve().parent / "data" / "smoke-v1.h5"


def test_unit_suffixes():
    assert unit_suffix("Pa") == "_Pa"
    assert unit_suffix("1/s") == "_1_per_s"
    assert unit_suffix("m^3/(s*A*Pa^0.5)") == "_m3_per_s_A_Pa0.5"
    assert unit_suffix("") == unit_suffix("-") == ""


def test_every_parameter_of_every_run_with_units_and_metrics():
    pd = pytest.importorskip("pandas")
    df = to_frame(OLD)
    records = read_table(OLD)
    assert len(df) == len(records) and list(df["run_id"]) == [r.run_id for r in records]
    for col in (
        "rig.actuator.beta_e_Pa",
        "controller.k_o_1_per_s",
        "reference.T_s",
        "rig.valve.Cv1_m3_per_s_A_Pa0.5",
        "sim.Ts_s",
        "peak_current_mA",
        "verdict",
    ):
        assert col in df.columns, col  # fmt: skip
    params = [c for c in df.columns if c.startswith(("rig.", "controller.", "reference."))]
    assert not df[params].isna().any().any()  # every parameter filled, not only the varied
    for r, (_, row) in zip(records, df.iterrows(), strict=True):
        case = read_case(OLD, r.run_id)
        assert row["controller.k_o_1_per_s"] == case["controller"]["k_o"]
        assert row["rig.actuator.beta_e_Pa"] == case["rig"]["actuator"]["beta_e"]
        m = r.metrics["rise_time_s"]
        assert row["rise_time_s"] == m or (math.isnan(m) and math.isnan(row["rise_time_s"]))
    assert all(isinstance(v, str) for v in df["study"]) and isinstance(df["verdict"][0], str)
    assert pd.api.types.is_float_dtype(df["rig.actuator.beta_e_Pa"])


def test_units_follow_the_case_kinds():
    units = case_units({"controller": {"kind": "pid"}, "reference": {"kind": "pulse"}})
    assert units["controller.Kp"] == "A/N" and units["reference.t_on"] == "s"
    assert "controller.k_o" not in units  # a PID has no k_o
