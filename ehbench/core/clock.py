"""The one clock of ehbench: UTC, ISO 8601 to the second, as stored in results files,
journals, baselines and the nightly history (``2026-12-15T15:07:41Z``)."""

from __future__ import annotations

from datetime import datetime, timezone

ISO_FORMAT = "%Y-%m-%dT%H:%M:%SZ"


def now_iso() -> str:
    """The current time in UTC, ISO 8601 (``YYYY-MM-DDTHH:MM:SSZ``)."""
    return datetime.now(timezone.utc).strftime(ISO_FORMAT)


def parse_iso(text: str) -> datetime:
    """Inverse of :func:`now_iso` (a timezone-aware UTC datetime); ValueError otherwise."""
    return datetime.strptime(text, ISO_FORMAT).replace(tzinfo=timezone.utc)


def today_iso() -> str:
    """Today's date in UTC, ISO 8601 (``YYYY-MM-DD``): the date part of :func:`now_iso`."""
    return now_iso()[:10]
