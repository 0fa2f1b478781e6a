"""The report of a results file: the paper's figures, metric tables and the claims table.

``build_report(results, out_dir)`` (:mod:`ehbench.report.build`) reads the HDF5 file only
and never simulates. The parts are pure: :mod:`~ehbench.report.figures` and
:mod:`~ehbench.report.metric_figures` (data -> matplotlib Figure),
:mod:`~ehbench.report.tables` (rows of strings, Markdown), :mod:`~ehbench.analysis.claims`
(docs/claims.md as functions of the stored metrics), :mod:`~ehbench.report.html` (the page).
Around them: :mod:`~ehbench.report.cases` (stored cases: windows, labels, the reader),
:mod:`~ehbench.report.drawing` (drawing and saving each figure) and
:mod:`~ehbench.report.plan` (which figures a file gets).
"""

from __future__ import annotations

from typing import Any

__all__ = ["build_report"]


def build_report(*args: Any, **kwargs: Any) -> Any:
    """See :func:`ehbench.report.build.build_report` (imported lazily: matplotlib is slow)."""
    from ehbench.report.build import build_report as _build

    return _build(*args, **kwargs)
