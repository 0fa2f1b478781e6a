"""The claims under sensor noise: each claim set again on its ``*_noisy`` groups, decided on
the ensemble mean of the seeds and on every seed alone ("holds in k of N seeds").

A noisy claim set is the groups ``<claim group><set suffix>_noisy`` (``ko_noisy``,
``comparison_alt_noisy``, ``cv@x_noisy``), whose cases carry a ``noise`` block
(:mod:`ehbench.study.noise`). The checks are those of the noise-free claims, unchanged
(same functions, same thresholds), on two kinds of evidence:

- the **ensemble mean**: one record per family, the metrics and the verdict of the
  ensemble-mean force (:mod:`ehbench.analysis.ensemble`);
- **seed k** (k = 1..N): the k-th seed of every family, as an experimenter who ran the
  study once would see it.

A noisy set without ``integrator_check`` (the integration tolerance of C13 is a property of
the integrator, not of the sensors) borrows the noise-free set's. The verdict counts as
"k of N" the seeds on which the claim holds; N is the smallest family's seed count.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from ehbench.analysis.claims.evidence import CaseInfo, Evidence
from ehbench.analysis.claims.sets import CLAIM_GROUPS, VARIANT_SEP, parse_set
from ehbench.analysis.claims.table import ClaimResult, Onset, evaluate_claims
from ehbench.analysis.ensemble import Ensemble, families
from ehbench.store import RunRecord

NOISY_SUFFIX = "_noisy"
#: Groups a noisy set may borrow from the noise-free set of the same suffix.
BORROWED = ("integrator_check",)


def parse_noisy(name: str) -> tuple[str, str] | None:
    """(claim group, set suffix) of a ``*_noisy`` group name, else None: ``ko_noisy`` ->
    ('ko', ''), ``ko_alt_noisy`` -> ('ko', '_alt')."""
    if not name.endswith(NOISY_SUFFIX) or VARIANT_SEP in name:  # no noisy rig variants
        return None
    return parse_set(name[: -len(NOISY_SUFFIX)])


@dataclass(frozen=True)
class NoisyClaim:
    """One claim of a noisy set: its verdict on the ensemble mean and on each seed."""

    mean: ClaimResult
    seeds: tuple[ClaimResult, ...]

    @property
    def id(self) -> str:
        return self.mean.id

    @property
    def k(self) -> int:
        """Seeds on which the claim holds."""
        return sum(r.holds is True for r in self.seeds)

    @property
    def n(self) -> int:
        return len(self.seeds)

    @property
    def n_undecided(self) -> int:
        return sum(r.holds is None for r in self.seeds)

    def seeds_text(self) -> str:
        """'k of N seeds' (', u undecided' when some seeds cannot decide)."""
        u = self.n_undecided
        return f"{self.k} of {self.n} seeds" + (f", {u} undecided" if u else "")


@dataclass(frozen=True)
class NoisySet:
    """The evidence of one noisy claim set: on the ensemble mean, and per seed."""

    suffix: str  #: the noise-free set's suffix ('' or '_alt' ...)
    mean: Evidence
    seeds: tuple[Evidence, ...]
    borrowed: tuple[str, ...] = ()  #: groups taken from the noise-free set (`BORROWED`)


def noisy_sets(
    records: Sequence[RunRecord],
    ens: Sequence[Ensemble],
    cases: Mapping[str, CaseInfo],
    free: Mapping[str, Evidence] | None = None,
) -> dict[str, NoisySet]:
    """The noisy claim sets present, by the suffix of their noise-free set; ``ens`` are the
    ensembles of the records' families, ``free`` the noise-free sets (for `BORROWED`)."""
    by_id = {(e.family.study, e.family.label): e for e in ens}
    mean_groups: dict[str, dict[str, list[RunRecord]]] = {}
    seed_groups: dict[str, dict[str, list[tuple[RunRecord, ...]]]] = {}
    infos = dict(cases)
    for fam in families(records):
        parsed = parse_noisy(fam.study)
        e = by_id.get((fam.study, fam.label))
        if parsed is None or e is None:
            continue
        group, suffix = parsed
        mean_groups.setdefault(suffix, {}).setdefault(group, []).append(e.record)
        seed_groups.setdefault(suffix, {}).setdefault(group, []).append(fam.runs)
        if fam.runs[0].run_id in cases:
            infos[e.record.run_id] = cases[fam.runs[0].run_id]
    out = {}
    for suffix, groups in mean_groups.items():
        borrowed = {}
        base = (free or {}).get(suffix)
        if base is not None:
            borrowed = {g: tuple(base.groups[g]) for g in BORROWED if g in base.groups}
        tag = suffix + NOISY_SUFFIX

        def evidence(picked: Mapping[str, Sequence[RunRecord]]) -> Evidence:
            g = {**borrowed, **{k: tuple(v) for k, v in picked.items()}}  # noqa: B023
            return Evidence({k: g[k] for k in CLAIM_GROUPS if k in g}, infos, tag)  # noqa: B023

        fams = seed_groups[suffix]
        n = min(len(runs) for runs_list in fams.values() for runs in runs_list)
        per_seed = tuple(
            evidence({g: [runs[k] for runs in lst] for g, lst in fams.items()}) for k in range(n)
        )
        out[suffix] = NoisySet(suffix, evidence(groups), per_seed, tuple(borrowed))
    return out


def _borrowed(r: ClaimResult, ns: NoisySet) -> ClaimResult:
    """The result with a borrowed group named as what it is (the checks name a group by the
    evidence's suffix: ``integrator_check_noisy`` is ``integrator_check``, noise-free)."""
    detail = r.detail
    for g in ns.borrowed:
        detail = detail.replace(f"{g}{ns.mean.suffix}", f"{g}{ns.suffix} (noise-free)")
    return r if detail == r.detail else replace(r, detail=detail)


def evaluate_noisy(
    sets: Mapping[str, NoisySet], onset: Mapping[str, Onset] | None = None
) -> dict[str, list[NoisyClaim]]:
    """Every claim of every noisy set: its verdict on the mean and per seed."""
    out = {}
    for suffix, ns in sets.items():
        mean = [_borrowed(r, ns) for r in evaluate_claims(ns.mean, onset)]
        per_seed = [[_borrowed(r, ns) for r in evaluate_claims(ev, onset)] for ev in ns.seeds]
        out[suffix] = [NoisyClaim(m, tuple(s[j] for s in per_seed)) for j, m in enumerate(mean)]
    return out
