"""What ``ehbench identify`` writes: the parameter file, the estimates table, the residuals,
and the fit-residual figure.

- ``FILE.yaml``: beta_e, Cv and C_L as unit strings, the PlantModel fields a spec's
  ``controller.model: {from_file: FILE.yaml}`` reads (per-port values as comments);
- ``FILE.md`` / ``FILE.json``: estimates against the rig's truth with confidence intervals;
- ``FILE_residuals.npz``: per record and chamber, ``<label>.<side>.t``, ``.residual`` and
  ``.y`` (the filtered target) [s, m^3/s], for the fit-residual figure
  (:func:`plot_residuals`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from ehbench.identify.estimate import DISPLAY

if TYPE_CHECKING:
    from ehbench.identify.result import IdentifyResult

MODEL_ROWS = (("beta_e", "beta"), ("Cv", "Cv"), ("C_L", "C_L"))


def _fmt(v: float, kind: str) -> str:
    return f"{v / DISPLAY[kind][1]:.5g}"


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def table_rows(result: IdentifyResult) -> list[dict[str, Any]]:
    """The estimates table as plain dicts, in display units (None where not a number: the
    truth of a spool the rig does not simulate)."""
    out = []
    for r in result.rows:
        lo, hi = r.interval(result.z)
        unit, size = DISPLAY[r.kind]
        out.append({"name": r.name, "unit": unit, "estimate": r.value / size,
                    "se": r.se / size, "ci_low": lo / size, "ci_high": hi / size,
                    "truth": _num(r.truth / size), "error_pct": _num(r.error_pct),
                    "truth_in_ci": bool(lo <= r.truth <= hi)})  # fmt: skip
    return out


def format_table(result: IdentifyResult) -> str:
    """Markdown table of the estimates against the rig's truth, with the intervals."""
    pct = f"{100 * result.spec.analysis.confidence:g} %"
    lines = [f"| parameter | estimate | {pct} interval | truth | error | unit |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for r in result.rows:
        lo, hi = r.interval(result.z)
        lines.append(f"| {r.name} | {_fmt(r.value, r.kind)} | [{_fmt(lo, r.kind)}, "
                     f"{_fmt(hi, r.kind)}] | {_fmt(r.truth, r.kind)} | {r.error_pct:+.2f} % "
                     f"| {DISPLAY[r.kind][0]} |")  # fmt: skip
    return "\n".join(lines)


def model_yaml(result: IdentifyResult) -> str:
    """The parameter file: PlantModel fields as unit strings; the rest as comments."""
    head = [
        f"# ehbench identify: {result.spec.name}, {len(result.fits)} records; "
        "controller.model: {from_file: <this file>}",
        "# per-port estimates:",
    ]
    head += [f"#   {r.name}: {_fmt(r.value, r.kind)} {DISPLAY[r.kind][0]}"
             for r in result.rows if r.name not in dict(MODEL_ROWS)]  # fmt: skip
    body = {n: f"{_fmt(result.row(n).value, k)} {DISPLAY[k][0]}" for n, k in MODEL_ROWS}
    return "\n".join(head) + "\n" + yaml.safe_dump(body, sort_keys=False)


def output_paths(model_path: Path) -> dict[str, Path]:
    """The parameter file ``X.yaml`` and its siblings ``X.md``, ``X.json``,
    ``X_residuals.npz``."""
    stem = str(model_path.with_suffix(""))
    return {"model": model_path, "md": Path(stem + ".md"), "json": Path(stem + ".json"),
            "npz": Path(stem + "_residuals.npz")}  # fmt: skip


def residual_arrays(result: IdentifyResult) -> dict[str, np.ndarray]:
    """``<label>.<side>.{t, residual, y}`` for every record and chamber."""
    out = {}
    for f in result.fits:
        for side in ("bottom", "top"):
            fit = getattr(f, side)
            for key in ("t", "residual", "y"):
                out[f"{f.label}.{side}.{key}"] = getattr(fit, key)
    return out


def write_outputs(result: IdentifyResult, model_path: str | Path) -> dict[str, Path]:
    """Write the parameter file, the table (.md, .json) and the residuals (.npz)."""
    paths = output_paths(Path(model_path))
    paths["model"].parent.mkdir(parents=True, exist_ok=True)
    paths["model"].write_text(model_yaml(result))
    paths["md"].write_text(f"# Identification: {result.spec.name}\n\n{format_table(result)}\n")
    doc = {
        "name": result.spec.name,
        "confidence": result.spec.analysis.confidence,
        "records": [f.label for f in result.fits],
        "estimates": table_rows(result),
    }
    paths["json"].write_text(json.dumps(doc, indent=2))
    np.savez_compressed(paths["npz"], **residual_arrays(result))
    return paths


def plot_residuals(result: IdentifyResult, path: str | Path) -> Path:
    """Fit residuals of both chambers of every record, in % of the target's rms."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    for ax, side in zip(axes, ("bottom", "top"), strict=True):
        for f in result.fits:
            fit = getattr(f, side)
            rel = 100.0 * fit.residual / np.sqrt(np.mean(fit.y**2))
            ax.plot(fit.t, rel, lw=0.6, label=f.label)
        ax.set_ylabel(f"{side}: residual [% rms flow]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4)
    axes[1].set_xlabel("t [s]")
    fig.suptitle(f"Identification fit residuals: {result.spec.name}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
