"""Coverage of the identification's 95 % intervals (docs/identification.md, issue 19).

For three rig truths (Table A.1 and two far from it) and 20 noise seeds each, the short
experiment (one run of each chirp) is identified; printed per truth and parameter: the
share of intervals that hold the truth, the mean error and the mean error over the mean
half-width. Nothing is asserted (the acceptance is tests/test_identify_coverage.py).
"""

from __future__ import annotations

import time
from pathlib import Path

from ehbench.identify.coverage import TRUTHS, coverage_study, format_coverage

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "identify.yaml"
SEEDS = 20


def main() -> None:
    start = time.perf_counter()
    rows = coverage_study(SPEC, TRUTHS, SEEDS)
    print(format_coverage(rows))
    print(f"{len(TRUTHS)} truths x {SEEDS} seeds: {time.perf_counter() - start:.0f} s", flush=True)


if __name__ == "__main__":
    main()
