"""Write ``experiments/calibration.yaml``: the claims of CLAIMS.md across rig variants.

The calibration of the ``paper`` preset (``docs/calibration.md``) as a study of its own:
the base case and the claim groups of ``experiments/robustness.yaml`` (comparison, ko,
beta_e, cv, cl, ports, integrator_check) repeated for each variant of the rig's truth,
one parameter at a time around the calibrated preset, every value inside the ranges of
``docs/rig-notes.md``. A variant's groups are named ``<group>@<variant>`` and share
its ``set:`` of rig (or sim) keys, so the report judges each variant as a claim set of its
own and draws the claims matrix (``docs/report.md``). The preset's own value of each
parameter is not repeated: the ``@nominal`` set is the calibrated preset.

Only the rig's truth changes: the controllers keep their beliefs (the NLC's Table A.1
model with V_b = V_t = 40 cm^3; the PID and LSFI gains of their tuning procedures, tuned on
the nominal preset, and the LSFI's design model with the preset pad's K_s, m_p = 10 kg). Retuning
per variant is out of scope.

Deterministic: the same repository gives the same file. Usage (``make calibration`` runs
it, then the study and its report)::

    .venv/bin/python experiments/make_calibration.py            # writes the YAML
    .venv/bin/python experiments/make_calibration.py --check    # exit 1 if it is stale
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ehbench.core.units import to_si
from ehbench.rig.presets import PAPER_PAD, paper
from ehbench.sim.case import SimSettings

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "robustness.yaml"  #: base case and claim grids come from here
TARGET = HERE / "calibration.yaml"
BASE_KEYS = ("rig", "controller", "reference", "sim", "controllers")
#: the claim groups of robustness.yaml repeated per variant, in page order
GROUPS = ("comparison", "pid_ki", "ko", "beta_e", "cv", "cl", "ports", "integrator_check")
NOMINAL = "nominal"


@dataclass(frozen=True)
class Axis:
    """One rig parameter tried: its spec keys (all set to the same value), the values tried
    (variant name -> YAML value), the RIG-NOTES range in SI, and the SI unit.

    Parameters
    ----------
    what : str
        What the parameter is (for the comment of the YAML).
    keys : tuple of str
        Dotted spec keys set together (e.g. V_b and V_t).
    values : tuple of (str, Any)
        (variant name, value as written in the YAML) for every value tried, nominal included.
    lo, hi : float
        RIG-NOTES range [SI unit], inclusive.
    unit : str
        SI unit of the keys ('' for dimensionless, 'bool' for a switch).
    source : str
        Where the range is stated.
    """

    what: str
    keys: tuple[str, ...]
    values: tuple[tuple[str, Any], ...]
    lo: float
    hi: float
    unit: str
    source: str


AXES: tuple[Axis, ...] = (
    Axis(
        "specimen stiffness K_s",
        ("rig.specimen.K_s",),
        (
            ("Ks_0.5MN", "0.5 MN/m"),
            ("Ks_1MN", "1 MN/m"),
            ("Ks_3MN", "3 MN/m"),
            ("Ks_5MN", "5 MN/m"),
            ("Ks_pad", f"{PAPER_PAD.K_s!r} N/m"),
            ("Ks_30MN", "30 MN/m"),
        ),
        0.5e6,
        30e6,
        "N/m",
        "specimen stiffness 0.5 to 30 MN/m (bonded neoprene pad, from its shape factor)",
    ),
    Axis(
        "spool natural frequency f_n",
        ("rig.valve.f_n",),
        (("spool_80Hz", "80 Hz"), ("spool_100Hz", "100 Hz"), ("spool_160Hz", "160 Hz")),
        80.0,
        160.0,
        "Hz",
        "spool dynamics 80 to 160 Hz",
    ),
    Axis(
        "spool damping ratio zeta",
        ("rig.valve.zeta",),
        (("zeta_0.5", 0.5), ("zeta_0.6", 0.6), ("zeta_0.8", 0.8)),
        0.5,
        0.8,
        "",
        "spool damping 0.5 to 0.8",
    ),
    Axis(
        "spool lap u1..u4 (current-equivalent, 50 mA rated)",
        tuple(f"rig.valve.u{j}" for j in range(1, 5)),
        (
            ("lap_overlap_0.5pct", "-0.25 mA"),
            ("lap_zero", "0 mA"),
            ("lap_underlap_0.1pct", "0.05 mA"),
        ),
        -0.05 * 0.05,
        0.05 * 0.05,
        "A",
        "spool lap a few % of rated opening, either sign (here within 5 %)",
    ),
    Axis(
        "chamber volumes V_b = V_t",
        ("rig.actuator.V_b", "rig.actuator.V_t"),
        (("V_30cm3", "30 cm^3"), ("V_40cm3", "40 cm^3"), ("V_45cm3", "45 cm^3")),
        30e-6,
        45e-6,
        "m^3",
        "hydraulic stiffness 9 to 13 MN/m for V = 45 to 30 cm^3",
    ),
    Axis(
        "moving mass m_p",
        ("rig.actuator.m_p",),
        (("mp_5kg", "5 kg"), ("mp_10kg", "10 kg"), ("mp_20kg", "20 kg")),
        5.0,
        20.0,
        "kg",
        "moving mass 5 to 20 kg",
    ),
    Axis(
        "computation delay sim.delay [samples]",
        ("sim.delay",),
        (("delay_0", 0.0), ("delay_0.5", 0.5), ("delay_1", 1.0)),
        0.0,
        1.0,
        "",
        "computation delay 0 or 1 sample (0.5: within the sample)",
    ),
    Axis(
        "hose model rig.supply.lines",
        ("rig.supply.lines",),
        (("hose_off", False), ("hose_on", True)),
        0.0,
        1.0,
        "bool",
        "stated 3 m hoses; off: constant p_S, p_R at the valve",
    ),
)


def _preset_value(key: str) -> Any:
    """The calibrated preset's value of a dotted key (rig.* from paper(), sim.* defaults)."""
    section, *path = key.split(".")
    obj: Any = paper() if section == "rig" else SimSettings()
    for part in path:
        obj = getattr(obj, part)
    return obj


def _si(value: Any, unit: str) -> float:
    if unit == "bool":
        return float(bool(value))
    return to_si(value, unit) if unit else float(value)


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-15)


@dataclass(frozen=True)
class Variant:
    """A claim set: its name, the keys it sets (YAML values) and a one-line comment."""

    name: str
    sets: tuple[tuple[str, Any], ...]
    comment: str
    note: str = ""


def variants(axes: Sequence[Axis] = AXES) -> list[Variant]:
    """The nominal set, then each axis's values other than the preset's, in order.

    Raises ValueError if a value is outside its RIG-NOTES range, if no value of an axis is
    the preset's own (the axis would not be centred on the calibration), or if two
    variants share a name.
    """
    out = [Variant(NOMINAL, (), "the calibrated paper preset (docs/calibration.md)")]
    for ax in axes:
        nominal = {_si(_preset_value(k), ax.unit) for k in ax.keys}
        if len(nominal) != 1:
            raise ValueError(f"{ax.what}: the preset's {ax.keys} differ ({sorted(nominal)})")
        (nom,) = nominal
        at_nominal = [v for _, v in ax.values if _same(_si(v, ax.unit), nom)]
        if not at_nominal:
            raise ValueError(f"{ax.what}: no value tried is the preset's ({nom:g} {ax.unit})")
        for name, value in ax.values:
            si = _si(value, ax.unit)
            if not (ax.lo - 1e-12 * abs(ax.lo) <= si <= ax.hi + 1e-12 * abs(ax.hi)):
                raise ValueError(f"{ax.what} = {value!r} is outside [{ax.lo:g}, {ax.hi:g}]")
            if _same(si, nom):
                continue
            out.append(
                Variant(
                    name,
                    tuple((k, value) for k in ax.keys),
                    f"{ax.what} = {_show(value)} (preset: {_show(at_nominal[0])})",
                    f"RIG-NOTES: {ax.source}",
                )
            )
    names = [v.name for v in out]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate variant names in {names}")
    return out


def _show(value: Any) -> str:
    """A value as the YAML comment shows it (strings as written)."""
    return value if isinstance(value, str) else json.dumps(value)


def _flow(value: Any) -> str:
    """A YAML flow scalar or list (JSON is valid YAML flow; strings quoted)."""
    return json.dumps(value)


def _anchor(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)


def read_source(source: Path = SOURCE) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the source spec, its base-case sections) of a generated study; ValueError if it
    lacks one of the claim groups GROUPS."""
    doc = yaml.safe_load(source.read_text())
    missing = [g for g in GROUPS if g not in doc.get("groups", {})]
    if missing:
        raise ValueError(f"{source.name} has no group(s) {', '.join(missing)}")
    return doc, {k: doc[k] for k in BASE_KEYS if k in doc}


def render(source: Path = SOURCE) -> str:
    """The text of calibration.yaml, from robustness.yaml's base case and claim groups."""
    doc, base = read_source(source)
    vs = variants()
    lines = [
        "# generated by experiments/make_calibration.py; do not edit by hand",
        "# (make calibration regenerates it, runs the study and renders reports/calibration/).",
        "#",
        "# The calibration of the paper preset as a study (docs/calibration.md): the base case",
        f"# and the claim groups of {source.name}, repeated for {len(vs)} claim sets: the",
        "# calibrated preset (@nominal) and one rig parameter at a time moved to the other",
        "# values tried, inside the ranges of docs/rig-notes.md. A group named",
        "# <group>@<variant> is claim group <group> of claim set @<variant>; the report judges",
        "# each set and draws the",
        "# claims matrix (docs/report.md). Only the rig's truth (and sim.delay) changes: the",
        "# controllers keep their nominal beliefs (NLC: Table A.1 model, V_b = V_t = 40 cm^3)",
        "# and the PID and LSFI keep their default gains, tuned on the nominal preset (not",
        "# retuned per variant). Every set has integrator_check, so C13's tolerance is measured",
        "# on each variant's own rig.",
        "name: calibration",
        "description: the claims of docs/claims.md across rig variants around the calibrated paper "
        "preset",
        yaml.safe_dump(base, sort_keys=False, default_flow_style=False, width=100).rstrip(),
        "",
        "groups:",
    ]
    return "\n".join(lines + group_lines(doc, vs)) + "\n"


def group_lines(doc: dict, vs: Sequence[Variant], groups: Sequence[str] = GROUPS) -> list[str]:
    """The YAML lines of the ``groups:`` block: each claim group of ``doc`` (a loaded
    robustness.yaml) repeated per variant as ``<group>@<variant>``, the variant's keys in a
    shared ``set:`` anchor and each group's ``vary:`` anchored at the first (nominal) set.
    Shared with experiments/make_claims_map.py."""
    lines: list[str] = []
    for v in vs:
        lines.append(f"  # --- @{v.name}: {v.comment}")
        if v.note:
            lines.append(f"  #     {v.note}")
        for k, group in enumerate(groups):
            body = doc["groups"][group]
            lines.append(f"  {group}@{v.name}:")
            if "mode" in body:
                lines.append(f"    mode: {body['mode']}")
            own = list(body.get("set", {}).items())  # a group's own set (pid_ki: the kind)
            if own:
                lines.append("    set:")
                lines += [f"      {key}: {_flow(val)}" for key, val in [*v.sets, *own]]
            elif v.sets:
                if k == 0:
                    lines.append(f"    set: &{_anchor(v.name)}")
                    lines += [f"      {key}: {_flow(val)}" for key, val in v.sets]
                else:
                    lines.append(f"    set: *{_anchor(v.name)}")
            if v.name == NOMINAL:
                lines.append(f"    vary: &{_anchor(group)}")
                lines += [f"      {key}: {_flow(val)}" for key, val in body["vary"].items()]
            else:
                lines.append(f"    vary: *{_anchor(group)}")
    return lines


def generator_main(
    argv: Sequence[str] | None,
    doc: str,
    target: Path,
    text: Callable[[], str],
    n_sets: int,
    script: str,
) -> int:
    """The command line of a generated study (this one and make_claims_map.py): write
    ``target`` (or, with --check, exit 1 if it differs from what would be written)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare with the file")
    ap.add_argument("-o", "--out", type=Path, default=target, help="output file")
    args = ap.parse_args(argv)
    rendered = text()
    if args.check:
        current = args.out.read_text() if args.out.is_file() else ""
        if current != rendered:
            print(f"{args.out} is stale: run {script}", file=sys.stderr)
            return 1
        return 0
    args.out.write_text(rendered)
    print(f"{args.out}: {n_sets} claim sets x {len(GROUPS)} groups")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Write TARGET (or, with --check, exit 1 if it differs from what would be written)."""
    return generator_main(
        argv, __doc__, TARGET, render, len(variants()), "experiments/make_calibration.py"
    )


if __name__ == "__main__":
    sys.exit(main())
