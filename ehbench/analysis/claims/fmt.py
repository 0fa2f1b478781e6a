"""Formatting of the claims' numbers and sub-test verdicts in their ``detail`` text (the
helpers the check modules share)."""

from __future__ import annotations

import math

from ehbench.store import RunRecord


def _ms(v: float) -> str:
    return "inf (did not settle)" if v == math.inf else f"{1e3 * v:.2f} ms"


def _pct(v: float) -> str:
    return f"{v:.2f} %"


def _ok(flag: bool) -> str:
    return "ok" if flag else "FAILS"


def _frac(x: float) -> str:
    """A fraction as a percentage in the table's style: 0.05 -> '5 %'."""
    return f"{100 * x:g} %"


def _run_verdict(rec: RunRecord) -> str:
    """' (run verdict: X)' for a run whose verdict is not 'ok', else ''."""
    return "" if rec.verdict == "ok" else f" (run verdict: {rec.verdict})"


def _r(v: float) -> float:
    """A number for the table: 4 significant digits (inf kept)."""
    return v if not math.isfinite(v) else float(f"{v:.4g}")


def _mm(v: float) -> str:
    return f"{v:.3f}"


def _branch(a: bool, b: bool, names: tuple[str, str]) -> str:
    """Which branch of 'a or b' held, in words."""
    if a and b:
        return "both branches hold"
    if a or b:
        return f"the {names[0] if a else names[1]} branch holds"
    return "neither branch holds"
