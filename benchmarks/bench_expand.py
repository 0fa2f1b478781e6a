"""Expansion: the parent's cost per listed case of ``iter_expand``, the fast paths
(:mod:`ehbench.study.rows`: sampled and grid groups) against the general per-case path they
replace (``groups._study_case``, the fast paths turned off), alternated in this process, best
of REPEAT each [us per case]. Printed, not asserted.

Specs: the 200-case grid of ``bench_study`` (10 k_o values x 20 beta_e factors), the
paper's experiments (``experiments/robustness.yaml``: 532 cases, 448 of them noise seeds,
made with the grid's rows on the fast path, by one template per case on the general one)
and ``experiments/claims_map.yaml`` (1020 cases in 340
small groups, so a group's base and template weigh), and ``experiments/mc.yaml`` (200 Monte
Carlo cases). The load average is printed with the figures.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import bench_study  # noqa: E402 - the 200-case grid spec

REPEAT = int(os.environ.get("EHBENCH_EXPAND_REPEAT", "9"))


def _per_case_us(spec, general: bool) -> float:
    """One expansion of ``spec`` [us per case], the fast paths off if ``general``."""
    from ehbench.study import groups

    fast = groups._grid_cases, groups._sampled_cases
    if general:
        groups._grid_cases = groups._sampled_cases = lambda *a: None  # type: ignore[assignment]
    try:
        t0 = time.perf_counter()
        n = sum(1 for _ in groups.iter_expand(spec))
        return (time.perf_counter() - t0) / n * 1e6
    finally:
        groups._grid_cases, groups._sampled_cases = fast


def main() -> dict[str, float]:
    """Print and return the per-case cost of each spec's expansion, fast and general."""
    from ehbench.study.spec import load_spec

    tmp = Path(tempfile.mkdtemp(prefix="ehbench-expand-")) / "grid.yaml"
    tmp.write_text(bench_study.SPEC)
    specs = {
        "200-case grid": tmp,
        "robustness.yaml": ROOT / "experiments" / "robustness.yaml",
        "claims_map.yaml": ROOT / "experiments" / "claims_map.yaml",
        "mc.yaml": ROOT / "experiments" / "mc.yaml",
    }
    print(f"load average {os.getloadavg()[0]:.2f}; best of {REPEAT}, alternated")
    fig: dict[str, float] = {}
    for name, path in specs.items():
        spec = load_spec(path)
        _per_case_us(spec, False)  # warm: pint's cache, memoised conversions
        best = {False: float("inf"), True: float("inf")}
        for _ in range(REPEAT):
            for general in (True, False):
                best[general] = min(best[general], _per_case_us(spec, general))
        fig[f"{name}_fast_us"], fig[f"{name}_general_us"] = best[False], best[True]
        print(
            f"{name:16s} {best[True]:7.1f} us/case general, {best[False]:6.1f} fast "
            f"({best[True] / best[False]:.1f}x)",
            flush=True,
        )
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return fig


if __name__ == "__main__":
    main()
