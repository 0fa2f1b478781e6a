"""Optional imports: the one-line fix when an extra is missing."""

from __future__ import annotations


def require_salib() -> None:
    """ImportError with the one-line fix if SALib is missing."""
    try:
        import SALib  # noqa: F401
    except ImportError:
        raise ImportError(
            "sensitivity groups need SALib (pip install 'ehbench[sensitivity]')"
        ) from None
