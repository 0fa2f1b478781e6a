"""What the analysis reads from a stored case dict (``store.read_case``): its reference's
step events and its controller values by dotted key. Pure, no files; the report's windows
and the claims' step sizes both come from here, so they never disagree."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ehbench.core import mappings
from ehbench.reference import REFERENCES, StepEvent


def reference_events(case: Mapping[str, Any]) -> tuple[StepEvent, ...]:
    """The step events of a stored case's reference (() if its kind has none or is unknown)."""
    ref = dict(case.get("reference", {}))
    cls_ = REFERENCES.get(ref.pop("kind", ""))
    if cls_ is None:
        return ()
    try:
        return tuple(
            cls_(**{k: tuple(v) if isinstance(v, list) else v for k, v in ref.items()}).steps()
        )
    except (TypeError, ValueError):
        return ()


def apply_event(case: Mapping[str, Any]) -> StepEvent | None:
    """The first "apply" event of a stored case's reference, or None."""
    return next((e for e in reference_events(case) if e.label == "apply"), None)


def flatten(prefix: str, d: Mapping[str, Any]) -> dict[str, float]:
    """The numbers of a nested mapping by dotted key under ``prefix`` (booleans left out)."""
    return {k: float(v) for k, v in mappings.flatten(d, prefix).items()
            if isinstance(v, (int, float)) and not isinstance(v, bool)}  # fmt: skip
