"""The identification spec (``experiments/identify.yaml``): strict schema and the experiments.

Top-level keys: ``name``, ``description``, ``rig`` (the truth, as in any spec), ``controller``
(:class:`~ehbench.control.position.PositionPIParams`), ``chirps`` (a list of
:class:`ChirpSpec`), ``experiment``, ``sim`` (without duration and seed, set per chirp),
``known`` and ``analysis``. Unknown keys are errors; every error names its key path
(``chirps[1].f1: ...``). Quantities are SI numbers or strings with units.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ehbench.control.model import PlantModel
from ehbench.control.position import PositionChirp, PositionPIParams
from ehbench.core.fields import check_bounds, fld
from ehbench.core.strict import SpecError, merge
from ehbench.rig.params import RigParams
from ehbench.sim.case import Case, SimSettings

TOP_KEYS = ("name", "description", "rig", "controller", "chirps", "experiment", "sim",
            "known", "analysis")  # fmt: skip
POSITION_SIGNALS = ("filtered", "raw")
SPOOL_MODELS = ("fitted", "datasheet", "none")
SUPPLY_MODELS = ("measured", "known")
NOISE_SOURCES = ("record", "hold")
_PM = PlantModel()


@dataclass(frozen=True)
class ChirpSpec:
    """One position sweep about a mean position, linear in frequency."""

    offset: float = fld(0.0, "m", "mean piston position")
    amplitude: float = fld(1.5e-3, "m", "sweep amplitude", lo=0.0, lo_open=True)
    f0: float = fld(2.0, "Hz", "start frequency", lo=0.0, lo_open=True)
    f1: float = fld(20.0, "Hz", "end frequency", lo=0.0, lo_open=True)
    duration: float = fld(4.0, "s", "sweep duration", lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class Experiment:
    """How the chirps are run: hold before each sweep, run-out after it, repeats, seeds."""

    settle: float = fld(0.5, "s", "hold at the offset before the sweep (the former noise "
                        "estimate, noise_from: hold)", lo=0.0, lo_open=True)  # fmt: skip
    tail: float = fld(0.3, "s", "hold after the sweep (filter run-out)", lo=0.0, lo_open=True)
    repeats: int = fld(1, "", "runs of each chirp, each with its own noise seed", lo=1)
    seed: int = fld(0, "", "base noise seed (chirp j, repeat r: seed + j*repeats + r)", lo=0)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class Known:
    """What the lab knows besides the records: geometry, supply, the LVDT filter and the
    valve's datasheet spool dynamics. In a spec the geometry, supply and LVDT filter
    default to the rig's own values (the paper: geometry "could be calculated fairly
    easily"), see :func:`known_from_rig`; the spool values are a datasheet's."""

    A_b: float = fld(_PM.A_b, "m^2", "bottom piston area", lo=0.0, lo_open=True)
    A_t: float = fld(_PM.A_t, "m^2", "top piston area", lo=0.0, lo_open=True)
    V_b: float = fld(_PM.V_b, "m^3", "bottom volume at x_p = 0", lo=0.0, lo_open=True)
    V_t: float = fld(_PM.V_t, "m^3", "top volume at x_p = 0", lo=0.0, lo_open=True)
    p_S: float = fld(_PM.p_S, "Pa", "supply pressure (analysis.supply: known)", lo=0.0,
                     lo_open=True)  # fmt: skip
    p_R: float = fld(_PM.p_R, "Pa", "return pressure (analysis.supply: known)", lo=0.0)
    f_lvdt: float = fld(30.0, "Hz", "LVDT low-pass cut-off (position_signal: filtered)",
                        lo=0.0, lo_open=True)  # fmt: skip
    spool_f_n: float = fld(120.0, "Hz", "datasheet spool natural frequency (the start of "
                           "the fit with spool: fitted)", lo=0.0, lo_open=True)  # fmt: skip
    spool_zeta: float = fld(0.7, "", "datasheet spool damping ratio", lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class Analysis:
    """How the records become regressors and estimates (docs/identification.md)."""

    position_signal: str = fld("filtered", "", "'filtered' (the 30 Hz LVDT x_m) or 'raw'")
    spool: str = fld("fitted", "", "'fitted' (f_n, zeta from the datasheet start), "
                     "'datasheet', 'none' (x_v = i)")  # fmt: skip
    supply: str = fld("measured", "", "p_S, p_R: 'measured' at the valve ports, or 'known'")
    cutoff: float = fld(30.0, "Hz", "zero-phase Butterworth cut-off", lo=0.0, lo_open=True)
    order: int = fld(4, "", "Butterworth order (run forward and backward)", lo=1, hi=8)
    trim: float = fld(0.2, "s", "dropped at the end of each record (filter edge)", lo=0.0)
    bias_correction: bool = fld(True, "", "subtract the pressure-noise covariance "
                                "(measured on the records) from the normal equations")  # fmt: skip
    noise_from: str = fld("record", "", "where the pressure noise variance is measured: "
                          "'record' (4th differences, whole records, every transducer) or "
                          "'hold' (2nd differences on the holds, chambers)")  # fmt: skip
    confidence: float = fld(0.95, "", "two-sided confidence level of the intervals",
                            lo=0.0, hi=0.9999, lo_open=True)  # fmt: skip
    hac_lags: int = fld(0, "", "Newey-West lags; 0: 2 / (cutoff Ts)", lo=0)

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.position_signal not in POSITION_SIGNALS:
            raise ValueError(f"position_signal: {self.position_signal!r} is not one of "
                             f"{', '.join(POSITION_SIGNALS)}")  # fmt: skip
        if self.spool not in SPOOL_MODELS:
            raise ValueError(f"spool: {self.spool!r} is not one of {', '.join(SPOOL_MODELS)}")
        if self.noise_from not in NOISE_SOURCES:
            raise ValueError(f"noise_from: {self.noise_from!r} is not one of "
                             f"{', '.join(NOISE_SOURCES)}")  # fmt: skip
        if self.supply not in SUPPLY_MODELS:
            raise ValueError(f"supply: {self.supply!r} is not one of "
                             f"{', '.join(SUPPLY_MODELS)}")  # fmt: skip


@dataclass(frozen=True)
class IdentifySpec:
    """A parsed identification spec: the rig truth and the whole procedure."""

    name: str
    rig: RigParams
    controller: PositionPIParams
    chirps: tuple[ChirpSpec, ...]
    experiment: Experiment = Experiment()
    sim: SimSettings = SimSettings()
    known: Known = Known()
    analysis: Analysis = Analysis()
    description: str = ""


def known_from_rig(rig: RigParams) -> Known:
    """The rig's geometry, supply and LVDT cut-off as known values; datasheet spool."""
    a, s = rig.actuator, rig.supply
    return Known(A_b=a.A_b, A_t=a.A_t, V_b=a.V_b, V_t=a.V_t, p_S=s.p_S, p_R=s.p_R,
                 f_lvdt=rig.sensors.f_lvdt)  # fmt: skip


def _mapping(doc: dict[str, Any], key: str) -> dict[str, Any]:
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise SpecError(f"{key}: expected a mapping, got {value!r}")
    return dict(value)


def _chirps(doc: dict[str, Any]) -> tuple[ChirpSpec, ...]:
    items = doc.get("chirps")
    if not isinstance(items, list) or not items:
        raise SpecError(f"chirps: expected a non-empty list of chirps, got {items!r}")
    return tuple(merge(ChirpSpec, c, f"chirps[{j}]") for j, c in enumerate(items))


def _sim(doc: dict[str, Any]) -> SimSettings:
    sec = _mapping(doc, "sim")
    for key in ("duration", "seed"):
        if key in sec:
            raise SpecError(f"sim.{key}: set per chirp (experiment.settle/tail, "
                            f"experiment.seed), not here")  # fmt: skip
    return merge(SimSettings, sec, "sim")


def build_identify_spec(doc: dict[str, Any], default_name: str = "identify") -> IdentifySpec:
    """The :class:`IdentifySpec` of a raw document; errors name the key path."""
    from ehbench.study.spec import build_rig

    unknown = sorted(set(doc) - set(TOP_KEYS))
    if unknown:
        raise SpecError(f"{unknown[0]}: unknown key (expected one of {', '.join(TOP_KEYS)})")
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise SpecError(f"name: expected a non-empty string, got {name!r}")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise SpecError(f"description: expected a string, got {description!r}")
    rig = build_rig(_mapping(doc, "rig"))
    return IdentifySpec(
        name=name,
        description=description,
        rig=rig,
        controller=merge(PositionPIParams, _mapping(doc, "controller"), "controller"),
        chirps=_chirps(doc),
        experiment=merge(Experiment, _mapping(doc, "experiment"), "experiment"),
        sim=_sim(doc),
        known=merge(known_from_rig(rig), _mapping(doc, "known"), "known"),
        analysis=merge(Analysis, _mapping(doc, "analysis"), "analysis"),
    )


def load_identify_spec(path: str | Path, overrides: list[str] | tuple[str, ...] = ()
                       ) -> IdentifySpec:  # fmt: skip
    """Read an identification spec, apply ``key.path=value`` overrides, validate."""
    from ehbench.study.spec import apply_override, parse_override, read_yaml

    p = Path(path)
    if not p.is_file():
        raise SpecError(f"{path}: no such spec file")
    doc = copy.deepcopy(read_yaml(p.read_text(), str(path)))
    for item in overrides:
        apply_override(doc, *parse_override(item))
    return build_identify_spec(doc, p.stem)


def experiment_cases(spec: IdentifySpec) -> list[Case]:
    """One closed-loop case per chirp and repeat: PI position control on the rig truth,
    holding the offset for ``settle`` before the sweep and ``tail`` after it."""
    ex, cases = spec.experiment, []
    for j, c in enumerate(spec.chirps):
        ref = PositionChirp(c.offset, c.amplitude, c.f0, c.f1, ex.settle, c.duration)
        for r in range(ex.repeats):
            sim = dataclasses.replace(spec.sim, duration=ex.settle + c.duration + ex.tail,
                                      seed=ex.seed + j * ex.repeats + r)  # fmt: skip
            cases.append(Case(spec.rig, "position_pi", spec.controller, "position_chirp", ref,
                              sim, label=f"chirp{j}.r{r}"))  # fmt: skip
    return cases
