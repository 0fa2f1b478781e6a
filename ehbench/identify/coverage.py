"""Coverage study of the identification intervals: for several rig truths and many noise
seeds, how often the intervals contain the truth, and the mean error against the
interval's half-width (docs/identification.md, ``benchmarks/bench_identify_coverage.py``,
``tests/test_identify_coverage.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ehbench.identify.pipeline import identify
from ehbench.identify.schema import load_identify_spec


def _truth(beta: str, cv: tuple[float, ...], c_l: str, *more: str) -> tuple[str, ...]:
    ports = (f"rig.valve.Cv{j + 1}={v} cm^3/(s*mA*MPa^0.5)" for j, v in enumerate(cv))
    return (f"rig.actuator.beta_e={beta}", f"rig.actuator.C_L={c_l}", *ports, *more)


#: The truths of the study: the paper preset (Table A.1) and two far from it.
TRUTHS: dict[str, tuple[str, ...]] = {
    "Table A.1 (850 MPa)": (),
    "issue 19 (640 MPa)": _truth("640 MPa", (3.10, 2.50, 2.95, 2.60), "0.9 cm^3/(s*MPa)"),
    "1200 MPa, spool 140 Hz / 0.75": _truth(
        "1200 MPa",
        (3.10, 2.50, 2.90, 2.60),
        "1.2 cm^3/(s*MPa)",
        "rig.valve.f_n=140 Hz",
        "rig.valve.zeta=0.75",
    ),  # fmt: skip
}
#: The short experiment of the study: one run of each chirp (~2 s per identification).
SHORT = ("experiment.repeats=1",)


@dataclass(frozen=True)
class Coverage:
    """One parameter of one truth over the seeds: the share of intervals holding the truth
    [-], the mean error [% of the truth] and the mean error over the mean half-width [-]
    (a bias), with the standard error of that ratio over the seeds."""

    truth: str
    name: str
    coverage: float
    mean_error_pct: float
    bias_ratio: float
    bias_ratio_se: float
    seeds: int


def coverage_study(spec: str | Path, truths: dict[str, tuple[str, ...]], seeds: int,
                   overrides: tuple[str, ...] = SHORT) -> list[Coverage]:  # fmt: skip
    """Identify every truth (overrides of ``spec``) with ``seeds`` noise seeds; one
    :class:`Coverage` per truth and estimated parameter."""
    out = []
    for label, truth in truths.items():
        runs = [identify(load_identify_spec(spec, [*overrides, *truth,
                                                   f"experiment.seed={1000 * s}"]))
                for s in range(seeds)]  # fmt: skip
        for name in (r.name for r in runs[0].rows):
            rows = [res.row(name) for res in runs]
            if not np.isfinite(rows[0].truth):
                continue
            err = np.array([r.value - r.truth for r in rows])
            half = np.array([r.se for r in rows]) * runs[0].z
            out.append(Coverage(
                label, name, float(np.mean(np.abs(err) <= half)),
                float(100.0 * np.mean(err) / rows[0].truth),
                float(np.mean(err) / np.mean(half)),
                float(np.std(err, ddof=1) / np.sqrt(seeds) / np.mean(half)), seeds))  # fmt: skip
    return out


def format_coverage(rows: list[Coverage], level: float = 0.95) -> str:
    """Markdown table: truth, parameter, coverage of the intervals, mean error, bias over
    half-width (+- its standard error over the seeds)."""
    lines = [f"| truth | parameter | {100 * level:g} % intervals holding the truth | "
             "mean error | mean error / half-width |", "|---|---|---|---|---|"]  # fmt: skip
    for c in rows:
        lines.append(f"| {c.truth} | {c.name} | {100 * c.coverage:.0f} % ({c.seeds} seeds) | "
                     f"{c.mean_error_pct:+.3f} % | {c.bias_ratio:+.2f} +- "
                     f"{c.bias_ratio_se:.2f} |")  # fmt: skip
    return "\n".join(lines)
