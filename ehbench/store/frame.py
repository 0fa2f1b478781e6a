"""Tidy data: a results file as one pandas DataFrame, a row per listed run.

Columns: ``run_id``, ``study``, ``label``, ``controller``, ``status``, ``verdict``, then
every value of the run's resolved case by dotted key (``rig.actuator.beta_e_Pa``: every
parameter of every run, not only the varied ones), then the metrics (whose keys carry their
units already: ``peak_current_mA``, ``rise_time_s``). A parameter column's name ends with
its SI unit as declared on the parameter dataclass field, made safe for a column name
(``m^3/(s*A*Pa^0.5)`` -> ``m3_per_s_A_Pa0.5``); dimensionless and text values have none.
Strings are ``str``, never bytes. pandas is an optional dependency (``ehbench[frame]``).
"""

from __future__ import annotations

import dataclasses
import re
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py

from ehbench.core.errors import EhbenchError
from ehbench.core.mappings import flatten
from ehbench.store.read import opened, read_case, read_table


class FrameError(EhbenchError, ImportError):
    """pandas is not installed."""


def _field_units(cls: Any, prefix: str) -> dict[str, str]:
    """The declared SI unit of every (nested) field of a parameter dataclass by dotted key."""
    out: dict[str, str] = {}
    if not dataclasses.is_dataclass(cls):
        return out
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}"
        sub = hints.get(f.name)
        if dataclasses.is_dataclass(sub):
            out.update(_field_units(sub, key))
        else:
            out[key] = str(f.metadata.get("unit", ""))
    return out


def case_units(case: Mapping[str, Any]) -> dict[str, str]:
    """Units of a stored case's values by dotted key (the classes chosen by the case's kinds)."""
    from ehbench.control import CONTROLLERS
    from ehbench.reference import REFERENCES
    from ehbench.rig.params import RigParams
    from ehbench.sim.case import SimSettings

    ctrl = CONTROLLERS.get(case.get("controller", {}).get("kind", ""))
    ref = REFERENCES.get(case.get("reference", {}).get("kind", ""))
    units = {**_field_units(RigParams, "rig"), **_field_units(SimSettings, "sim")}
    if ctrl is not None:
        units.update(_field_units(ctrl.params_cls, "controller"))
    if ref is not None:
        units.update(_field_units(ref, "reference"))
    return units


def unit_suffix(unit: str) -> str:
    """A unit as a column-name suffix: '' for none, ``Pa``, ``m3_per_s_A_Pa0.5``, ``1_per_s``."""
    if unit in ("", "-"):
        return ""
    s = unit.replace("^", "").replace("/", "_per_").replace("*", "_").replace(" ", "_")
    return "_" + re.sub(r"[()]", "", s).strip("_")


def case_columns(case: Mapping[str, Any]) -> dict[str, Any]:
    """A stored case's values by column name: dotted key plus its unit suffix."""
    units = case_units(case)
    flat = flatten({k: v for k, v in case.items() if k != "label"})
    return {k + unit_suffix(units.get(k, "")): v for k, v in flat.items()}


def to_frame(path: str | Path | h5py.File, study: str | None = None) -> Any:
    """The results file as a pandas DataFrame (module docstring); one study if given."""
    try:
        import pandas as pd
    except ImportError:
        raise FrameError("to_frame needs pandas (pip install 'ehbench[frame]')") from None
    rows = []
    with opened(path) as f:
        for r in read_table(f, study):
            row: dict[str, Any] = {
                "run_id": r.run_id, "study": r.study, "label": r.label,
                "controller": r.controller, "status": r.status, "verdict": r.verdict,
            }  # fmt: skip
            row.update(case_columns(read_case(f, r.run_id)))
            row.update(r.metrics)
            rows.append(row)
    return pd.DataFrame(rows)
