"""Write ``experiments/claims_map.yaml``: the claims of CLAIMS.md over the plausible rigs.

The claims map (``docs/claims-map.md``): the base case and the claim groups of
``experiments/robustness.yaml`` repeated for each point of the rig's truth, one parameter
at a time (an *axis*: specimen stiffness, Coulomb friction, spool bandwidth, computation
delay, chamber volumes) and on a small grid of two axes, every value inside the ranges of
``docs/rig-notes.md``. A point's groups are named ``<group>@<point>`` and share its
``set:`` of rig (or sim) keys, so the report judges each point as a claim set of its own
and draws the claims-by-parameter matrices (``ehbench.report.matrix``), which it infers
from the ``set:`` keys of the stored spec, not from the names.

The preset's own value of an axis is not a point of its own: the ``@nominal`` set is the
preset, and the report puts it in its column. An axis need not list the preset's value
(the preset may move; its column is then added where it falls). Only the rig's truth
changes: the controllers keep their nominal beliefs and tunings (as in calibration.yaml).

To add an axis, add one line to ``AXES`` (and its name to ``GRID`` to put it on the grid);
the machinery (``group_lines``, the YAML helpers) is experiments/make_calibration.py's.

Deterministic: the same repository gives the same file. Usage (``make claims-map`` runs
it, then the study, the onset search and the report)::

    .venv/bin/python experiments/make_claims_map.py            # writes the YAML
    .venv/bin/python experiments/make_claims_map.py --check    # exit 1 if it is stale
"""

from __future__ import annotations

import itertools
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_calibration import (  # noqa: E402  (the calibration's machinery, shared)
    GROUPS,  # noqa: F401  (the claim groups of every point; tests read them here)
    NOMINAL,
    SOURCE,
    Variant,
    _preset_value,
    _same,
    _show,
    _si,
    generator_main,
    group_lines,
    read_source,
)

HERE = Path(__file__).resolve().parent
TARGET = HERE / "claims_map.yaml"
STIFF, FRICTION = "K_s", "F_c"
CHOICE = "choice"  #: the unit of a categorical axis (lo, hi unused)


@dataclass(frozen=True)
class MapAxis:
    """One axis of the map: a short name, its spec keys (all set to the same value), the
    values tried as (point name, YAML value), the RIG-NOTES range [SI], SI unit, source.
    Unit ``CHOICE``: a categorical key (e.g. a model name); no range, compared as text."""

    name: str
    what: str
    keys: tuple[str, ...]
    values: tuple[tuple[str, Any], ...]
    lo: float
    hi: float
    unit: str
    source: str


def _ax(name, what, keys, values, lo, hi, unit, source) -> MapAxis:  # noqa: ANN001
    return MapAxis(name, what, tuple(keys), tuple(values), lo, hi, unit, source)


# --- THE AXES: one line per axis (name, what, keys, (point, value)..., lo, hi, SI unit,
# RIG-NOTES range). The physics' presliding parameters go here too, e.g.
#   _ax("sigma0", "LuGre bristle stiffness", ("rig.friction.sigma_0",),
#       (("sigma0_1e6", "1e6 N/m"), ...), lo, hi, "N/m", "docs/rig-notes.md: ..."),
# and a model switch as a categorical axis (unit CHOICE, no range):
#   _ax("friction", "friction model", ("rig.friction.model",), [("fric_tanh", "tanh")],
#       0.0, 0.0, CHOICE, "tanh kept as an option (docs/model.md)"),
AXES: tuple[MapAxis, ...] = (
    _ax(STIFF, "specimen stiffness K_s", ("rig.specimen.K_s",), [(f"Ks_{v}MN", f"{v} MN/m") for v in (1, 2, 3, 5, 10, 20, 30)], 0.5e6, 30e6, "N/m", "specimen stiffness 0.5 to 30 MN/m (bonded neoprene pad)"),  # noqa: E501
    _ax(FRICTION, "Coulomb friction F_c (F_s = F_c: no Stribeck)", ("rig.friction.F_c", "rig.friction.F_s"), [(f"Fc_{v}N", f"{v} N") for v in (0, 10, 60, 100)], 0.0, 100.0, "N", "Coulomb friction well below 1 % of the 10 kN stall force"),  # noqa: E501
    _ax("sigma0", "LuGre bristle stiffness sigma0", ("rig.friction.sigma0",), [(f"sigma0_{v / 1e6:g}MN", f"{v:g} N/m") for v in (1e5, 1e7)], 1e5, 1e7, "N/m", "presliding 300 to 3 um at F_c = 30 N (docs/rig-notes.md)"),  # noqa: E501
    _ax("sigma1", "LuGre bristle damping sigma1", ("rig.friction.sigma1",), [(f"sigma1_{v:g}", f"{v:g} N*s/m") for v in (0, 1000, 9000)], 0.0, 9.5e3, "N*s/m", "0 to 3 sqrt(sigma0 m_p): undamped to 1.5 x the critical 2 sqrt(sigma0 m_p) of the bristles (docs/rig-notes.md)"),  # noqa: E501
    _ax("friction", "friction model", ("rig.friction.model",), [("fric_tanh", "tanh")], 0.0, 0.0, CHOICE, "the tanh-smoothed Coulomb model, v_eps = 1 mm/s (docs/model.md)"),  # noqa: E501
    _ax("f_n", "spool natural frequency f_n", ("rig.valve.f_n",), [(f"spool_{v}Hz", f"{v} Hz") for v in (80, 120, 160)], 80.0, 160.0, "Hz", "spool dynamics 80 to 160 Hz"),  # noqa: E501
    _ax("delay", "computation delay sim.delay [samples]", ("sim.delay",), [(f"delay_{v:g}", v) for v in (0.0, 0.5, 1.0)], 0.0, 1.0, "", "computation delay 0 to 1 sample"),  # noqa: E501
    _ax("V", "chamber volumes V_b = V_t", ("rig.actuator.V_b", "rig.actuator.V_t"), [(f"V_{v}cm3", f"{v} cm^3") for v in (30, 35, 45)], 30e-6, 45e-6, "m^3", "hydraulic stiffness 9 to 13 MN/m for V = 45 to 30 cm^3"),  # noqa: E501
)
#: The small grid: (axis name, the values of that axis on the grid, by point name). Its
#: points with every other coordinate at the preset are the axes' own points (not repeated).
GRID: tuple[tuple[str, tuple[str, ...]], ...] = (
    (STIFF, ("Ks_1MN", "Ks_3MN", "Ks_10MN", "Ks_30MN")),
    (FRICTION, ("Fc_0N", "Fc_100N")),
)


def _axis(name: str, axes: Sequence[MapAxis]) -> MapAxis:
    found = [a for a in axes if a.name == name]
    if len(found) != 1:
        raise ValueError(f"GRID names axis {name!r}, which AXES has {len(found)} times")
    return found[0]


def _at_preset(ax: MapAxis, value: Any) -> bool:
    """Whether ``value`` is the preset's for every key of the axis."""
    if ax.unit == CHOICE:
        return all(str(value) == str(_preset_value(k)) for k in ax.keys)
    return all(_same(_si(value, ax.unit), _si(_preset_value(k), ax.unit)) for k in ax.keys)


def _points(ax: MapAxis) -> list[tuple[str, Any]]:
    """The axis's (point, value) pairs off the preset, each checked against its range."""
    out = []
    for name, value in ax.values:
        if ax.unit == CHOICE:
            if not _at_preset(ax, value):
                out.append((name, value))
            continue
        si = _si(value, ax.unit)
        if not (ax.lo - 1e-12 * abs(ax.lo) <= si <= ax.hi + 1e-12 * abs(ax.hi)):
            raise ValueError(f"{ax.what} = {value!r} is outside [{ax.lo:g}, {ax.hi:g}] {ax.unit}")
        if not _at_preset(ax, value):
            out.append((name, value))
    return out


def variants(
    axes: Sequence[MapAxis] = AXES, grid: Sequence[tuple[str, Sequence[str]]] = GRID
) -> list[Variant]:
    """@nominal, each axis's points off the preset (in table order), then the grid's points
    with no coordinate at the preset (row-major, first axis slowest).

    Raises ValueError for a value outside its range, a grid value its axis does not list
    (or that is the preset's), or two points of the same name.
    """
    out = [Variant(NOMINAL, (), "the preset (docs/calibration.md)")]
    for ax in axes:
        for name, value in _points(ax):
            out.append(
                Variant(
                    name,
                    tuple((k, value) for k in ax.keys),
                    f"axis {ax.name}: {ax.what} = {_show(value)}",
                    f"RIG-NOTES: {ax.source}",
                )
            )
    coords = []
    for axis_name, names in grid:
        ax = _axis(axis_name, axes)
        off = dict(_points(ax))
        bad = [n for n in names if n not in off]
        if bad:
            raise ValueError(f"GRID {axis_name}: {bad} not among the axis's points off the preset")
        coords.append([(ax, n, off[n]) for n in names])
    for combo in itertools.product(*coords) if coords else ():  # no GRID: no grid points
        out.append(
            Variant(
                "-".join(n for _, n, _ in combo),
                tuple((k, v) for ax, _, v in combo for k in ax.keys),
                "grid: " + ", ".join(f"{ax.name} = {_show(v)}" for ax, _, v in combo),
            )
        )
    names = [v.name for v in out]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate point names in {names}")
    return out


def render(source: Path = SOURCE) -> str:
    """The text of claims_map.yaml, from robustness.yaml's base case and claim groups."""
    doc, base = read_source(source)
    vs = variants()
    n_axis = sum(len(_points(a)) for a in AXES)
    lines = [
        "# generated by experiments/make_claims_map.py; do not edit by hand",
        "# (make claims-map regenerates it, runs the study and the onset search, and renders",
        "# reports/claims_map/). docs/claims-map.md explains the map.",
        "#",
        f"# The claim groups of {source.name}, repeated for {len(vs)} points of the rig's truth:",
        f"# the preset (@nominal), {n_axis} points one axis at a time ("
        + ", ".join(a.name for a in AXES)
        + ")",
        f"# and {len(vs) - 1 - n_axis} points of the grid "
        + " x ".join(f"{a} {len(v)}" for a, v in GRID)
        + ", inside the ranges of docs/rig-notes.md.",
        "# The controllers keep their nominal beliefs and tunings (not retuned per point).",
        "name: claims_map",
        "description: the claims of docs/claims.md over the plausible rigs, one parameter at a "
        "time and on a small grid",
        yaml.safe_dump(base, sort_keys=False, default_flow_style=False, width=100).rstrip(),
        "",
        "groups:",
    ]
    return "\n".join(lines + group_lines(doc, vs)) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Write TARGET (or, with --check, exit 1 if it differs from what would be written)."""
    return generator_main(
        argv, __doc__, TARGET, render, len(variants()), "experiments/make_claims_map.py"
    )


if __name__ == "__main__":
    sys.exit(main())
