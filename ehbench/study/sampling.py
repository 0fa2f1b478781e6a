"""Sampled study kinds: ``monte_carlo`` (seeded distributions) and ``sensitivity`` (SALib's
Morris and Sobol designs), parsed from a spec group into a zip :class:`ehbench.study.keys.Group`.

A sampled group is a design: a sample matrix (one row per case, one column per dotted key)
that is a pure function of the group (its keys, distributions or bounds), its ``seed`` and
its ``n``. :func:`parse_sampled_group` validates the group strictly (key paths and lines in
every error), draws the matrix and returns a ``zip`` group whose axes hold the sampled
values (SI numbers, or :class:`ehbench.study.keys.Scale` factors with ``scale: true``), so the
cases are built, labelled, hashed and stored exactly like those of a grid. The row of a case
is its ``position`` in the group; :mod:`ehbench.analysis.gsa` analyses the stored metrics in that
order. ``docs/spec-format.md`` ("Sampled groups") describes the format.

Monte Carlo draws each key from its own stream, ``numpy.random.default_rng(SeedSequence(
seed, spawn_key=(crc32(key),)))``, by inverse CDF of open-interval uniforms: adding a key
does not change the others' samples, and the first n samples of a larger n are the same.
"""

from __future__ import annotations

import dataclasses
import json
import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ehbench.core.strict import SpecError, merge
from ehbench.core.units import SIValue, to_si
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.study import keys
from ehbench.study.bases import group_base, parse_controllers
from ehbench.study.keys import STRUCTURAL, Axis, Group, Scale
from ehbench.study.spec import Spec

SAMPLED_KINDS = ("monte_carlo", "sensitivity")
GROUP_KINDS = ("grid", *SAMPLED_KINDS)
METHODS = ("sobol", "morris")
#: distribution -> its parameters (values in the key's unit, or factors with scale: true;
#: lognormal's sigma is the standard deviation of ln x [-])
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "normal": ("mean", "sd"),
    "uniform": ("low", "high"),
    "lognormal": ("median", "sigma"),
    "truncated_normal": ("mean", "sd", "low", "high"),
}
DIMENSIONLESS = ("sigma",)  #: distribution parameters without the key's unit
COMMON_KEYS = ("kind", "description", "n", "seed", "set", "metrics")
MC_KEYS = (*COMMON_KEYS, "sample")
GSA_KEYS = (*COMMON_KEYS, "method", "bounds", "levels", "second_order")
#: metrics a sampled group analyses when it does not list its own
DEFAULT_METRICS = ("overshoot_pct", "rise_time_s", "settling_time_s", "peak_current_mA")
DEFAULT_LEVELS = 4  #: Morris grid levels
_U53 = float(2**53)
MC_BLOCK = 1 << 16  #: Monte Carlo samples drawn and transformed at once


@dataclass(frozen=True)
class Distribution:
    """One sampled key: distribution name and parameters [SI, or factors if ``scale``]."""

    key: str
    dist: str
    params: tuple[tuple[str, float], ...]
    scale: bool = False

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF at probabilities ``u`` in (0, 1)."""
        p = dict(self.params)
        if self.dist == "uniform":
            return p["low"] + (p["high"] - p["low"]) * u
        from scipy import special

        if self.dist == "normal":
            return p["mean"] + p["sd"] * special.ndtri(u)
        if self.dist == "lognormal":
            return p["median"] * np.exp(p["sigma"] * special.ndtri(u))
        a, b = (p["low"] - p["mean"]) / p["sd"], (p["high"] - p["mean"]) / p["sd"]
        return truncnorm_ppf(u, a, b, p["mean"], p["sd"])


def truncnorm_ppf(q: np.ndarray, a: float, b: float, loc: float, scale: float) -> np.ndarray:
    """``scipy.stats.truncnorm.ppf(q, a, b, loc, scale)`` for probabilities ``q`` in the
    open (0, 1) and a < b, scale > 0, bitwise: the same ``scipy.special`` calls on arrays of
    the same shapes as scipy's ``truncnorm_gen._ppf`` and ``rv_continuous.ppf`` make
    (scipy 1.17; tests/test_sampling.py compares the two), without importing
    ``scipy.stats``, which costs a Monte Carlo study's parent about half a second (most of
    what a profile of the expansion books to the ppf)."""
    from scipy import special as sc

    shape = np.shape(q)
    q = np.atleast_1d(np.asarray(q, dtype=np.float64)).ravel()
    a_, b_ = np.full(q.shape, float(a)), np.full(q.shape, float(b))
    if a < 0:  # ppf_left
        log_phi = sc.logsumexp([sc.log_ndtr(a_), np.log(q) + _log_gauss_mass(a_, b_)], axis=0)
        x = sc.ndtri_exp(log_phi)
    else:  # ppf_right
        log_phi = sc.logsumexp([sc.log_ndtr(-b_), np.log1p(-q) + _log_gauss_mass(a_, b_)], axis=0)
        x = -sc.ndtri_exp(log_phi)
    return (x * np.full(q.shape, float(scale)) + np.full(q.shape, float(loc))).reshape(shape)


def _log_gauss_mass(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """scipy.stats' ``_log_gauss_mass`` for arrays of one (a, b): log of the Gaussian mass
    in [a, b], worked in the left tail."""
    from scipy import special as sc

    def left(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return sc.logsumexp([sc.log_ndtr(b), sc.log_ndtr(a) + np.pi * 1j], axis=0)

    out = np.full_like(a, fill_value=np.nan, dtype=np.complex128)
    if b[0] <= 0:
        out[:] = left(a, b)
    elif a[0] > 0:
        out[:] = left(-b, -a)
    else:
        out[:] = sc.log1p(-sc.ndtr(a) - sc.ndtr(-b))
    return np.real(out)


@dataclass(frozen=True)
class Design:
    """A sampled group's design: what :mod:`ehbench.analysis.gsa` needs to analyse its runs.

    ``bounds`` [SI, or factors where ``scale``] for a sensitivity group; ``dists`` for a
    Monte Carlo group. ``block`` is the number of consecutive rows that belong together
    (a Sobol base sample: D + 2 rows, 2 D + 2 with second order; a Morris trajectory:
    D + 1 rows; a Monte Carlo case: 1 row).
    """

    study: str
    kind: str
    keys: tuple[str, ...]
    scale: tuple[bool, ...]
    n: int
    seed: int
    metrics: tuple[str, ...]
    method: str = ""
    bounds: tuple[tuple[float, float], ...] = ()
    levels: int = DEFAULT_LEVELS
    second_order: bool = False
    dists: tuple[Distribution, ...] = ()

    @property
    def block(self) -> int:
        d = len(self.keys)
        if self.kind == "monte_carlo":
            return 1
        if self.method == "morris":
            return d + 1
        return 2 * d + 2 if self.second_order else d + 2

    @property
    def n_cases(self) -> int:
        return self.n * self.block

    def problem(self) -> dict[str, Any]:
        """SALib's problem definition."""
        return {"num_vars": len(self.keys), "names": list(self.keys), "bounds": self.bounds}

    def to_json(self) -> str:
        """The design as canonical JSON (metrics excluded): its identity in the results."""
        d = dataclasses.asdict(self)
        d.pop("metrics")
        return json.dumps(d, sort_keys=True, default=list)

    def matrix(self) -> np.ndarray:
        """The sample matrix, shape (n_cases, len(keys)) [SI, or factors]."""
        if self.kind == "monte_carlo":
            return monte_carlo_matrix(self.dists, self.n, self.seed)
        return sensitivity_matrix(self)

    def columns(self) -> list[np.ndarray]:
        """The matrix's columns (for Monte Carlo drawn one by one: no stacked copy)."""
        if self.kind == "monte_carlo":
            return [monte_carlo_column(d, self.n, self.seed) for d in self.dists]
        x = sensitivity_matrix(self)
        return [np.array(x[:, j]) for j in range(x.shape[1])]


# --- the samples (pure functions) --------------------------------------------------------


def key_stream(seed: int, key: str) -> np.random.Generator:
    """The random stream of one key of a group: a function of (seed, key) only."""
    return np.random.default_rng(
        np.random.SeedSequence(seed, spawn_key=(zlib.crc32(key.encode()),))
    )


def open_uniform(rng: np.random.Generator, n: int) -> np.ndarray:
    """n uniforms in the open interval (0, 1): (k + 1/2) / 2^53, k uniform on [0, 2^53)."""
    return (rng.integers(0, 2**53, size=n, dtype=np.int64) + 0.5) / _U53


def monte_carlo_column(dist: Distribution, n: int, seed: int) -> np.ndarray:
    """n samples of ``dist`` on the stream of its key, vectorised in blocks of MC_BLOCK
    draws (the ppf's temporaries stay small; the values are bitwise those of one draw of
    n: the uniforms are consecutive draws of one stream and the ppf is elementwise)."""
    rng = key_stream(seed, dist.key)
    out = np.empty(n, dtype=np.float64)
    for start in range(0, n, MC_BLOCK):
        k = min(MC_BLOCK, n - start)
        out[start : start + k] = dist.ppf(open_uniform(rng, k))
    return out


def monte_carlo_matrix(dists: tuple[Distribution, ...], n: int, seed: int) -> np.ndarray:
    """(n, len(dists)) samples, column j from ``dists[j]`` on the stream of its key."""
    cols = [monte_carlo_column(d, n, seed) for d in dists]
    return np.column_stack(cols) if cols else np.empty((n, 0))


def sensitivity_matrix(design: Design) -> np.ndarray:
    """SALib's sample for the design: Saltelli's scheme on a scrambled Sobol sequence
    (``SALib.sample.sobol``) or Morris trajectories (``SALib.sample.morris``)."""
    if design.method == "morris":
        from SALib.sample import morris

        return np.asarray(
            morris.sample(design.problem(), design.n, num_levels=design.levels, seed=design.seed)
        )
    from SALib.sample import sobol

    return np.asarray(
        sobol.sample(
            design.problem(),
            design.n,
            calc_second_order=design.second_order,
            scramble=True,
            seed=design.seed,
        )
    )


# --- parsing -----------------------------------------------------------------------------


def sampled_count(body: dict[str, Any]) -> int:
    """Cases a sampled group will expand to, from its raw definition, without drawing it:
    Monte Carlo n, Sobol N (D + 2) (N (2 D + 2) with second order), Morris r (D + 1);
    0 where the group is malformed (its parsing reports that)."""
    n = body.get("n")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        return 0
    if body.get("kind") == "monte_carlo":
        return n
    bounds = body.get("bounds")
    d = len(bounds) if isinstance(bounds, dict) else 0
    if body.get("method") == "morris":
        return n * (d + 1)
    return n * (2 * d + 2 if body.get("second_order") is True else d + 2)


def parse_sampled_group(spec: Spec, name: str, body: dict[str, Any]) -> Group:
    """A ``monte_carlo`` or ``sensitivity`` group: validated, sampled, as a zip Group."""
    path = f"groups.{name}"
    kind = body.get("kind")
    if kind not in SAMPLED_KINDS:
        raise spec.error(f"{path}.kind", f"{kind!r} is not one of {', '.join(GROUP_KINDS)}")
    allowed = MC_KEYS if kind == "monte_carlo" else GSA_KEYS
    unknown = [k for k in body if k not in allowed]
    if unknown:
        raise spec.error(
            f"{path}.{unknown[0]}", f"unknown key for a {kind} group (expected one of "
            f"{', '.join(allowed)})",
        )  # fmt: skip
    description = body.get("description", "")
    if not isinstance(description, str):
        raise spec.error(f"{path}.description", f"expected a string, got {description!r}")
    fixed = keys.parse_set(spec, path, body, ())
    base = group_base(spec, parse_controllers(spec), Group(name, "zip", (), fixed), ())
    common = (_integer(spec, body, path, "n", 1), _integer(spec, body, path, "seed", 0))
    metrics = _metrics(spec, body, path)
    if kind == "monte_carlo":
        design = _monte_carlo(spec, name, body, base, common, metrics)
    else:
        design = _sensitivity(spec, name, body, base, common, metrics)
    absolute = [k for k, s in zip(design.keys, design.scale, strict=True) if not s]
    for key, _ in fixed:
        if key in absolute:  # a factor on a set value is fine: it scales that value
            where = "sample" if kind == "monte_carlo" else "bounds"
            raise spec.error(f"{path}.set.{key}", f"is also sampled in {path}.{where}")
    axes = _axes(spec, path, design)
    return Group(name, "zip", axes, fixed, description, design)


def _integer(spec: Spec, body: dict[str, Any], path: str, key: str, lo: int) -> int:
    if key not in body:
        raise spec.error(f"{path}.{key}", f"missing (a {body['kind']} group needs its {key})")
    value = body[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise spec.error(f"{path}.{key}", f"expected an integer >= {lo}, got {value!r}")
    return value


def _metrics(spec: Spec, body: dict[str, Any], path: str) -> tuple[str, ...]:
    raw = body.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(raw, list) or not raw:
        raise spec.error(f"{path}.metrics", f"expected a non-empty list of metrics, got {raw!r}")
    for j, m in enumerate(raw):
        if m not in ALL_METRIC_KEYS:
            raise spec.error(
                f"{path}.metrics[{j}]",
                f"{m!r} is not a metric (one of {', '.join(ALL_METRIC_KEYS)})",
            )
    if len(set(raw)) != len(raw):
        raise spec.error(f"{path}.metrics", "lists a metric twice")
    return tuple(raw)


def _field(case: Any, key: str) -> tuple[float, dataclasses.Field]:
    """(value, dataclass field) of a real-valued dotted key; SpecError naming the key."""
    section, *parts = key.split(".")
    obj: Any = getattr(case, section)
    at = section
    for j, part in enumerate(parts):
        names = (
            {f.name: f for f in dataclasses.fields(obj)} if dataclasses.is_dataclass(obj) else {}
        )
        if part not in names:
            raise SpecError(f"{at}.{part}: unknown key (expected one of {', '.join(names)})")
        value, at = getattr(obj, part), f"{at}.{part}"
        if j == len(parts) - 1:
            cls: Any = type(obj)
            if keys.field_hints(cls)[part] is not float:
                raise SpecError(f"{key}: a sampled key must be a real-valued field, got {value!r}")
            return float(value), names[part]
        obj = value
    raise SpecError(f"{key}: a sampled key names a field, not a section")


def _check_sampled_key(spec: Spec, path: str, key: Any, base: Any) -> tuple[float, str]:
    """(base value [SI], unit) of a sampled key."""
    keys.check_key(spec, path, key)
    if key in STRUCTURAL:
        raise spec.error(path, f"{key} is a name; only real-valued fields can be sampled")
    try:
        value, f = _field(base, key)
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}{spec.where(path)}") from None
    return value, str(f.metadata.get("unit", ""))


def _quantity(spec: Spec, path: str, value: Any, unit: str) -> float:
    try:
        x = to_si(value, unit)
    except ValueError as exc:
        raise spec.error(path, str(exc)) from None
    if not math.isfinite(x):
        raise spec.error(path, f"expected a finite number, got {value!r}")
    return x


def _monte_carlo(
    spec: Spec, name: str, body: dict, base: Any, common: tuple[int, int], metrics: tuple
) -> Design:
    path = f"groups.{name}.sample"
    raw = body.get("sample")
    if not isinstance(raw, dict) or not raw:
        raise spec.error(path, f"expected a non-empty mapping of key -> distribution, got {raw!r}")
    dists = tuple(_distribution(spec, f"{path}.{k}", k, v, base) for k, v in raw.items())
    return Design(
        name, "monte_carlo", tuple(raw), tuple(d.scale for d in dists), *common, metrics,
        dists=dists,
    )  # fmt: skip


def _distribution(spec: Spec, path: str, key: Any, raw: Any, base: Any) -> Distribution:
    _, unit = _check_sampled_key(spec, path, key, base)
    if not isinstance(raw, dict) or raw.get("dist") not in DISTRIBUTIONS:
        got = raw.get("dist") if isinstance(raw, dict) else raw
        raise spec.error(f"{path}.dist", f"{got!r} is not one of {', '.join(DISTRIBUTIONS)}")
    names = DISTRIBUTIONS[raw["dist"]]
    scale = raw.get("scale", False)
    if not isinstance(scale, bool):
        raise spec.error(f"{path}.scale", f"expected true or false, got {scale!r}")
    for k in raw:
        if k not in (*names, "dist", "scale"):
            raise spec.error(
                f"{path}.{k}", f"unknown key for {raw['dist']} (expected {', '.join(names)}, scale)"
            )
    params = {}
    for k in names:
        if k not in raw:
            raise spec.error(f"{path}.{k}", f"missing (a {raw['dist']} needs {', '.join(names)})")
        u = "" if scale or k in DIMENSIONLESS else unit
        params[k] = _quantity(spec, f"{path}.{k}", raw[k], u)
    _check_params(spec, path, raw["dist"], params)
    return Distribution(key, raw["dist"], tuple(params.items()), scale)


def _check_params(spec: Spec, path: str, dist: str, p: dict[str, float]) -> None:
    for k in ("sd", "sigma", "median"):
        if k in p and p[k] <= 0:
            raise spec.error(f"{path}.{k}", f"must be > 0, got {p[k]!r}")
    if "low" in p and not p["low"] < p["high"]:
        raise spec.error(f"{path}.high", f"must be > low ({p['low']!r}), got {p['high']!r}")


def _sensitivity(
    spec: Spec, name: str, body: dict, base: Any, common: tuple[int, int], metrics: tuple
) -> Design:
    from ehbench.core.optional import require_salib

    path = f"groups.{name}"
    try:
        require_salib()
    except ImportError as exc:
        raise spec.error(f"{path}.kind", str(exc)) from None
    method = body.get("method")
    if method not in METHODS:
        raise spec.error(f"{path}.method", f"{method!r} is not one of {', '.join(METHODS)}")
    n = common[0]
    if method == "sobol" and (n < 2 or n & (n - 1)):
        raise spec.error(
            f"{path}.n", f"sobol needs a power of 2 base samples (64, 128, ...), got {n}"
        )
    if method == "morris" and n < 2:
        raise spec.error(f"{path}.n", f"morris needs at least 2 trajectories, got {n}")
    levels, second = _method_options(spec, path, body, method)
    raw = body.get("bounds")
    if not isinstance(raw, dict) or not raw:
        raise spec.error(
            f"{path}.bounds", f"expected a non-empty mapping of key -> [low, high], got {raw!r}"
        )
    parsed = [_bounds(spec, f"{path}.bounds.{k}", k, v, base) for k, v in raw.items()]
    return Design(
        name, "sensitivity", tuple(raw), tuple(s for _, s in parsed), *common, metrics,
        method=method, bounds=tuple(b for b, _ in parsed), levels=levels, second_order=second,
    )  # fmt: skip


def _method_options(spec: Spec, path: str, body: dict, method: str) -> tuple[int, bool]:
    if method == "sobol" and "levels" in body:
        raise spec.error(f"{path}.levels", "is a morris option (sobol has no levels)")
    if method == "morris" and "second_order" in body:
        raise spec.error(f"{path}.second_order", "is a sobol option")
    levels = body.get("levels", DEFAULT_LEVELS)
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 2 or levels % 2:
        raise spec.error(f"{path}.levels", f"expected an even integer >= 2, got {levels!r}")
    second = body.get("second_order", False)
    if not isinstance(second, bool):
        raise spec.error(f"{path}.second_order", f"expected true or false, got {second!r}")
    return levels, second


def _bounds(
    spec: Spec, path: str, key: Any, raw: Any, base: Any
) -> tuple[tuple[float, float], bool]:
    """((low, high) [SI, or factors], scale) of one key; both ends valid values of the key."""
    value, unit = _check_sampled_key(spec, path, key, base)
    scale = isinstance(raw, dict)
    where = f"{path}.scale" if scale else path
    if scale and list(raw) != ["scale"]:
        raise spec.error(path, f"expected [low, high] or {{scale: [low, high]}}, got {raw!r}")
    pair = raw["scale"] if scale else raw
    if not isinstance(pair, list) or len(pair) != 2:
        raise spec.error(where, f"expected a list [low, high], got {pair!r}")
    lo, hi = (
        _quantity(spec, f"{where}[{j}]", v, "" if scale else unit) for j, v in enumerate(pair)
    )
    if not lo < hi:
        raise spec.error(f"{where}[1]", f"must be > low ({lo!r}), got {hi!r}")
    for j, end in enumerate((lo, hi)):  # the key's own bounds hold at both ends
        section, data = keys.nested(key, SIValue(end * value if scale else end))
        try:
            merge(getattr(base, section), data, section)
        except SpecError as exc:
            raise SpecError(f"{where}[{j}]: {exc}{spec.where(where)}") from None
    return (lo, hi), scale


class Column(Sequence):
    """The sampled values of one key: a float64 array, each value made a Scale factor
    (``scale``) or an SIValue when indexed (a case built from its row holds no more than
    its own values: 8 bytes a sample otherwise)."""

    def __init__(self, values: np.ndarray, scale: bool) -> None:
        self.array = np.ascontiguousarray(values, dtype=np.float64)
        self.array.flags.writeable = False
        self.scale = scale

    def __len__(self) -> int:
        return int(self.array.shape[0])

    def __getitem__(self, j: Any) -> Any:
        if isinstance(j, slice):
            return tuple(self[k] for k in range(*j.indices(len(self))))
        v = float(self.array[j])
        return Scale(v) if self.scale else SIValue(v)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Column):
            return NotImplemented
        return self.scale == other.scale and np.array_equal(self.array, other.array)

    def __hash__(self) -> int:
        return hash((self.scale, self.array.tobytes()))

    def __repr__(self) -> str:
        return f"Column({len(self)} {'factors' if self.scale else 'values'})"


def _axes(spec: Spec, path: str, design: Design) -> tuple[Axis, ...]:
    """The zip axes of a design: column j of the matrix (Scale factors where ``scale``)."""
    columns = design.columns()
    where = "sample" if design.kind == "monte_carlo" else "bounds"
    return tuple(
        Axis(key, Column(col, scale), f"{path}.{where}.{key}", "")  # type: ignore[arg-type]
        for key, scale, col in zip(design.keys, design.scale, columns, strict=True)
    )
