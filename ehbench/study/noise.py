"""A group's ``noise`` block: every case of the group repeated over N sensor-noise seeds.

``noise: {seeds: N, seed: s0}`` in a grid group turns each of its cases into N runs that
differ only in ``sim.seed`` (s0, s0 + 1, ..., s0 + N - 1; s0 defaults to 0). The runs of one
case are its *family*: they share the label (followed by ``, seed=<s>``) and every varied
value; ``sim.seed`` is added to their varied values (``params`` and ``given``), so the seed
is part of the run's content hash, the run id, and shows in the results file. Positions are
``position * N + k``. The ensemble metrics of a family are computed from the stored traces
(:mod:`ehbench.analysis.ensemble`), never stored as runs of their own.

Refused (a SpecError, exit 2): ``seeds`` not an integer >= 1, ``seed`` not an integer >= 0,
any other key, a group that also sets or varies ``sim.seed``, and a case whose sensors are
noise-free (``rig.sensors.p_noise``, ``x_noise`` and ``F_noise`` all 0): every seed would
give the same run, so the block can only be a mistake (quantisation alone is deterministic).

:func:`with_seeds` works on any iterable of cases and yields lazily, so it composes with a
streaming expansion. A grid group's fast path (:mod:`ehbench.study.rows`) makes the same runs
with its rows (tests/test_expand_fast.py compares the two).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the reading side (ehbench.analysis.ensemble) imports this module too
    from ehbench.sim.case import Case
    from ehbench.study.spec import Spec

NOISE_KEYS = ("seeds", "seed")
SEED_KEY = "sim.seed"  #: the varied key a seeded run carries in params and given
SEED_LABEL = ", seed="  #: label of a seeded run: '<family label>, seed=<s>'


@dataclass(frozen=True)
class Noise:
    """A parsed ``noise`` block: how many seeds, the first one, the spec path."""

    seeds: int
    seed: int = 0
    path: str = ""

    def values(self) -> range:
        """The seeds of a family, in order."""
        return range(self.seed, self.seed + self.seeds)


def _int(spec: Spec, path: str, value: Any, lo: int, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise spec.error(path, f"{what}, got {value!r}")
    return int(value)


def parse_noise(spec: Spec, group: str, body: Any) -> Noise | None:
    """The group's noise block (None without one); SpecError naming the key path."""
    if not isinstance(body, dict) or "noise" not in body:
        return None
    path = f"groups.{group}.noise"
    raw = body["noise"]
    if not isinstance(raw, dict):
        raise spec.error(path, f"expected a mapping with seeds (and seed), got {raw!r}")
    unknown = [k for k in raw if k not in NOISE_KEYS]
    if unknown:
        raise spec.error(
            f"{path}.{unknown[0]}", f"unknown key (expected one of {', '.join(NOISE_KEYS)})"
        )
    if "seeds" not in raw:
        raise spec.error(f"{path}.seeds", "missing (the number of noise seeds per case)")
    seeds = _int(spec, f"{path}.seeds", raw["seeds"], 1, "expected an integer >= 1")
    seed = _int(spec, f"{path}.seed", raw.get("seed", 0), 0, "expected an integer >= 0")
    for part in ("set", "vary"):
        keys = body.get(part)
        if isinstance(keys, dict) and SEED_KEY in keys:
            raise spec.error(
                f"groups.{group}.{part}.{SEED_KEY}", f"conflicts with {path} (it sets the seeds)"
            )
    return Noise(seeds, seed, path)


def seed_count(body: Any) -> int:
    """Runs per case of a raw group definition: its noise.seeds when valid, else 1 (parsing
    reports a bad block)."""
    raw = body.get("noise") if isinstance(body, dict) else None
    n = raw.get("seeds") if isinstance(raw, dict) else None
    return n if isinstance(n, int) and not isinstance(n, bool) and n >= 1 else 1


def is_noisy(case: Case) -> bool:
    """Whether a case's sensors draw random numbers (pressure, LVDT or load-cell noise)."""
    s = case.rig.sensors
    return s.p_noise > 0 or s.x_noise > 0 or s.F_noise > 0


def with_seeds(spec: Spec, noise: Noise | None, cases: Iterable[Any]) -> Iterator[Any]:
    """Each StudyCase of ``cases`` repeated over the seeds of ``noise`` (unchanged if None)."""
    if noise is None:
        yield from cases
        return
    for sc in cases:
        check_noisy(spec, noise, sc.label, sc.case)
        yield from _family(noise, sc)


def check_noisy(spec: Spec, noise: Noise, label: str, case: Case) -> None:
    """SpecError naming the noise block if the case (labelled ``label``) is noise-free."""
    if not is_noisy(case):
        raise spec.error(
            noise.path,
            f"'{label}' has noise-free sensors (rig.sensors.p_noise, x_noise and "
            "F_noise are 0): every seed would give the same run",
        )


def _family(noise: Noise, sc: Any) -> Iterator[Any]:
    """The runs of one case over the seeds; their run ids and JSON from one template of the
    case (:class:`ehbench.sim.case.IdentityTemplate`, the seed and the label cut in: the
    same texts as ``Case.identity`` of each run, without a ``to_dict`` per seed)."""
    from ehbench.sim.case import IdentityTemplate  # the reading side needs none of it

    template = IdentityTemplate(sc.case, (SEED_KEY,))
    for k, s in enumerate(noise.values()):
        sim = dataclasses.replace(sc.case.sim, seed=s)
        label = f"{sc.label}{SEED_LABEL}{s}"
        case = dataclasses.replace(sc.case, sim=sim, label=label)
        run_id, case_json = template.identity([s], label)
        yield dataclasses.replace(
            sc,
            position=sc.position * noise.seeds + k,
            label=label,
            params=(*sc.params, (SEED_KEY, s)),
            given=(*sc.given, (SEED_KEY, s)),
            case=case,
            run_id=run_id,
            case_json=case_json,
        )


def family_label(label: str) -> str:
    """The label of a seeded run without its ``, seed=<s>`` suffix."""
    head, sep, tail = label.rpartition(SEED_LABEL)
    return head if sep and tail.lstrip("-").isdigit() else label
