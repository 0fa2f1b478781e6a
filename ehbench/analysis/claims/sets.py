"""Claim sets: the claim groups, the set suffixes (``_alt``, rig variants ``@<variant>``)
and the split of a study's records into one :class:`~ehbench.analysis.claims.evidence.Evidence`
per set."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ehbench.analysis.claims.evidence import CaseInfo, Evidence
from ehbench.store import RunRecord

#: Group names the claims read (a second reference set adds the suffix ``_alt``).
CLAIM_GROUPS = (
    "comparison",
    "ko",
    "beta_e",
    "cv",
    "cl",
    "ports",
    "ports_equal",
    "integrator_check",
    "pid_ki",
)
SET_SUFFIXES = ("", "_alt")
#: A rig variant of a claim set: ``<group><suffix>@<variant>`` (``ko@Ks_3MN``, ``ko_alt@x``).
VARIANT_SEP = "@"


def parse_set(name: str) -> tuple[str, str] | None:
    """(claim group, set suffix) of a group name, or None if it is no claim group.

    The suffix is one of `SET_SUFFIXES`, optionally followed by ``@<variant>`` (a non-empty
    variant name): ``ko`` -> ('ko', ''), ``ko_alt`` -> ('ko', '_alt'), ``cv@spool_160Hz``
    -> ('cv', '@spool_160Hz'), ``ports_equal_alt@x`` -> ('ports_equal', '_alt@x').
    """
    head, sep, variant = name.partition(VARIANT_SEP)
    if sep and not variant:
        return None
    for group in CLAIM_GROUPS:
        for suffix in SET_SUFFIXES:
            if head == group + suffix:
                return group, suffix + sep + variant
    return None


def is_variant(suffix: str) -> bool:
    """Whether a set suffix names a rig variant (``@<variant>`` or ``_alt@<variant>``)."""
    return VARIANT_SEP in suffix


def split_sets(
    records: Sequence[RunRecord], cases: Mapping[str, CaseInfo] | None = None
) -> dict[str, Evidence]:
    """The claim sets present, by suffix: '' (plain group names), '_alt', and any rig variant
    ``@<variant>`` / ``_alt@<variant>`` found in the group names (`parse_set`).

    A set is present if it has at least one of `CLAIM_GROUPS`; each Evidence maps the group
    names without the suffix to their records. Order: '' and '_alt' first, then the variant
    sets in the order their first group appears in ``records``.
    """
    by_set: dict[str, dict[str, list[RunRecord]]] = {s: {} for s in SET_SUFFIXES}
    for r in records:
        parsed = parse_set(r.study)
        if parsed is not None:
            group, suffix = parsed
            by_set.setdefault(suffix, {}).setdefault(group, []).append(r)
    return {
        suffix: Evidence(
            {g: tuple(groups[g]) for g in CLAIM_GROUPS if g in groups}, dict(cases or {}), suffix
        )
        for suffix, groups in by_set.items()
        if groups
    }
