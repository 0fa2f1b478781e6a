"""The report's frequency-response and per-cycle pages, from the file's stored
``/frequency_response`` analysis (:mod:`ehbench.analysis.frequency`, written by ``ehbench
run`` after a completed study and by ``ehbench analyse``): Bode figures per controller
(measured points, the python-control quasi-linear loop and the plain Jacobian loop), the
bandwidth against the controller's beta_e and Cv mismatch, the per-cycle peaks and valleys
of a block-loading run, and their tables. Reads only; never simulates."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from ehbench.report.drawing import Drawn, save
from ehbench.report.tables import Table
from ehbench.sim.cycles import SUMMARY_KEYS
from ehbench.store.frequency_io import read_frequency

COLOURS = {"nlc": "tab:blue", "pid": "tab:orange", "lsfi": "tab:green"}
MARKERS = ("o", "s", "^", "v", "D")
NAN = float("nan")


def _num(x: Any, fmt: str) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _f(x: Any) -> float:
    return NAN if x is None else float(x)


def _colour(ctl: str) -> str:
    return COLOURS.get(ctl, "tab:gray")


def bode_figure(payload: dict[str, Any], study: str) -> Any:
    """Magnitude and lag per controller of one study's nominal curves."""
    curves = [c for c in payload["curves"] if c["study"] == study and c["point"] == "nominal"]
    ctls = list(dict.fromkeys(c["controller"] for c in curves))
    checks = {x["controller"]: x for x in payload["cross_checks"] if x["study"] == study}
    fig = Figure(figsize=(4.2 * len(ctls), 6.0))
    axes = fig.subplots(2, len(ctls), sharex=True, squeeze=False)
    for j, ctl in enumerate(ctls):
        am, ap = axes[0, j], axes[1, j]
        mine = sorted([c for c in curves if c["controller"] == ctl], key=lambda c: c["amplitude_N"])
        for k, c in enumerate(mine):
            lab = f"measured, {c['amplitude_N']:g} N"
            mk = MARKERS[k % len(MARKERS)]
            am.semilogx(
                c["frequencies_hz"],
                c["magnitude_db"],
                mk,
                color=_colour(ctl),
                alpha=1.0 - 0.45 * k,
                label=lab,
                ms=5,
            )
            ap.semilogx(
                c["frequencies_hz"],
                c["lag_deg"],
                mk,
                color=_colour(ctl),
                alpha=1.0 - 0.45 * k,
                ms=5,
            )
        x = checks.get(ctl)
        if x is not None:
            lab = f"quasi-linear loop, {x['amplitude_N']:g} N (python-control)"
            am.semilogx(x["dense_hz"], x["linear_db"], "-", color="k", lw=1.0, label=lab)
            ap.semilogx(x["dense_hz"], x["linear_lag_deg"], "-", color="k", lw=1.0)
            am.semilogx(
                x["dense_hz"],
                x["jacobian_db"],
                "--",
                color="0.5",
                lw=1.0,
                label="plain Jacobian loop",
            )
            ap.semilogx(x["dense_hz"], x["jacobian_lag_deg"], "--", color="0.5", lw=1.0)
        am.axhline(-3.0, color="0.7", lw=0.7, ls=":")
        for lvl in (45.0, 90.0):
            ap.axhline(lvl, color="0.7", lw=0.7, ls=":")
        am.set_title(ctl.upper())
        am.set_ylabel("magnitude F/F_d [dB]")
        ap.set_ylabel("phase lag [deg]")
        ap.set_xlabel("frequency [Hz]")
        am.grid(True, which="both", alpha=0.3)
        ap.grid(True, which="both", alpha=0.3)
        am.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"Closed-loop frequency response, study {study} (nominal rig)")
    fig.tight_layout()
    return fig


def _mismatch_series(payload: dict[str, Any], study: str) -> dict[str, dict[str, list]]:
    """key leaf -> controller -> [(factor, bandwidth, f45)] including the nominal point."""
    out: dict[str, dict[str, list]] = {}
    curves = [c for c in payload["curves"] if c["study"] == study]
    leaves = sorted({c["point"].split(" x")[0] for c in curves if c["point"] != "nominal"})
    for leaf in leaves:
        out[leaf] = {}
        for c in curves:
            if c["point"] == "nominal":
                fac = 1.0
            elif c["point"].startswith(leaf + " x"):
                fac = float(c["point"].split(" x")[1])
            else:
                continue
            out[leaf].setdefault(c["controller"], []).append(
                (fac, _f(c["bandwidth_hz"]), _f(c["f45_hz"]), c["f_max_hz"])
            )
    return out


def sensitivity_figure(payload: dict[str, Any], study: str) -> Any:
    """Bandwidth (and 45 deg lag frequency) against the mismatch factor, per key."""
    series = _mismatch_series(payload, study)
    fig = Figure(figsize=(5.0 * len(series), 4.0))
    axes = fig.subplots(1, len(series), squeeze=False)
    for j, (leaf, per) in enumerate(series.items()):
        ax = axes[0, j]
        for ctl, pts in per.items():
            pts = sorted(pts)
            fac = [p[0] for p in pts]
            ax.semilogx(fac, [p[1] for p in pts], "-o", color=_colour(ctl), label=f"{ctl} -3 dB")
            ax.semilogx(
                fac, [p[2] for p in pts], ":s", color=_colour(ctl), ms=4, label=f"{ctl} 45 deg"
            )
            top = max(p[3] for p in pts)
            for p in pts:
                if not math.isfinite(p[1]):  # beyond the range: drawn at its top, hollow
                    ax.semilogx([p[0]], [top], "o", mfc="none", color=_colour(ctl))
        ax.axvline(1.0, color="0.7", lw=0.7)
        ax.set_xlabel(f"controller's {leaf} / true value [-]")
        ax.set_ylabel("frequency [Hz]")
        ax.set_title(f"{leaf} mismatch")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Bandwidth under model mismatch, study {study} (hollow: beyond the range)")
    fig.tight_layout()
    return fig


def cycles_figure(runs: list[dict[str, Any]], study: str) -> Any:
    """Commanded and achieved peaks and valleys cycle by cycle, and the amplitude error and
    lag of each cycle, for the runs of one study (one line per controller)."""
    fig = Figure(figsize=(9.0, 8.0))
    (a1, a2, a3) = fig.subplots(3, 1, sharex=True)
    first = True
    for r in runs:
        rows = r["cycles"]
        if not rows:
            continue
        n = list(range(len(rows)))
        c = _colour(r["controller"])
        if first:
            a1.step(
                n,
                [x["peak_cmd_N"] / 1e3 for x in rows],
                "k-",
                where="mid",
                lw=1.0,
                label="commanded",
            )
            a1.step(n, [x["valley_cmd_N"] / 1e3 for x in rows], "k-", where="mid", lw=1.0)
            first = False
        a1.plot(
            n, [x["peak_N"] / 1e3 for x in rows], "o-", color=c, ms=3, lw=0.8, label=r["controller"]
        )
        a1.plot(n, [x["valley_N"] / 1e3 for x in rows], "v-", color=c, ms=3, lw=0.8)
        a2.plot(
            n,
            [x["amplitude_error_pct"] for x in rows],
            "o-",
            color=c,
            ms=3,
            lw=0.8,
            label=r["controller"],
        )
        a3.plot(n, [x["phase_lag_deg"] for x in rows], "o-", color=c, ms=3, lw=0.8)
        unsettled = [k for k, x in enumerate(rows) if x["settled"] < 0.5]
        for k in unsettled:
            a2.axvspan(k - 0.5, k + 0.5, color="0.92", zorder=0)
    a1.set_ylabel("peak / valley [kN]")
    a1.legend(fontsize=7, ncol=4)
    a2.set_ylabel("amplitude error [%]")
    a2.axhline(0.0, color="0.6", lw=0.7)
    a3.set_ylabel("phase lag [deg]")
    a3.set_xlabel("cycle (all blocks in order; grey: within the settling window)")
    for ax in (a1, a2, a3):
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"Per-cycle peaks, valleys, amplitude error and lag, study {study}")
    fig.tight_layout()
    return fig


def tables_of(payload: dict[str, Any]) -> list[Table]:
    """Bandwidth, cross-check and cyclic-summary tables."""
    out = []
    if payload["curves"]:
        rows = tuple(
            (
                c["study"],
                c["controller"],
                c["point"],
                _num(c["amplitude_N"], ".0f"),
                _num(c["bandwidth_hz"], ".1f"),
                _num(c["f45_hz"], ".1f"),
                _num(c["f90_hz"], ".1f"),
                _num(c["peak_db"], ".2f"),
                _num(c["peak_hz"], ".1f"),
                str(c["failed"]),
            )
            for c in payload["curves"]
        )
        out.append(
            Table(
                "Frequency response: -3 dB bandwidth and 45 / 90 deg lag frequencies ('-': not "
                "reached in the range; failed: points whose run did not finish)",
                (
                    "study",
                    "controller",
                    "point",
                    "amplitude [N]",
                    "-3 dB [Hz]",
                    "45 deg [Hz]",
                    "90 deg [Hz]",
                    "peak [dB]",
                    "at [Hz]",
                    "failed",
                ),
                rows,
            )
        )
    for x in payload["cross_checks"]:
        rows = tuple(
            (_num(f, ".2f"), _num(a, "+.3f"), _num(b, "+.2f"), _num(ja, "+.3f"), _num(jb, "+.2f"))
            for f, a, b, ja, jb in zip(
                x["frequencies_hz"],
                x["deviation_db"],
                x["deviation_deg"],
                x["jacobian_deviation_db"],
                x["jacobian_deviation_deg"],
                strict=True,
            )
        )
        verdict = (
            "within"
            if x["within"]
            else f"outside at {', '.join(f'{v:.1f}' for v in x['outside_hz'])} Hz"
        )
        out.append(
            Table(
                f"Cross-check {x['controller'].upper()} at {x['amplitude_N']:g} N, measured minus "
                f"python-control (tolerance {x['tol_db']} dB, {x['tol_deg']} deg below the "
                f"bandwidth): max {x['max_db_below_bw']:.3f} dB, {x['max_deg_below_bw']:.2f} deg, "
                f"{verdict}",
                ("f [Hz]", "quasi-linear dB", "quasi-linear deg", "Jacobian dB", "Jacobian deg"),
                rows,
            )
        )
    if payload["cyclic"]:
        keys = SUMMARY_KEYS  # ehbench.sim.cycles: one list of the run summaries
        fmts = ("+.2f", "+.1f", ".2f", ".2f", "+.2f", "+.2f", ".2f", ".0f", ".0f", ".0f")
        rows = tuple(
            (
                r["label"],
                r["status"],
                *(_num(_f(r["summary"].get(k)), f) for k, f in zip(keys, fmts, strict=True)),
            )
            for r in payload["cyclic"]
        )
        out.append(
            Table(
                "Cyclic runs, over the settled cycles (docs/metrics.md, Cyclic metrics; "
                "cycles to settle '-': the amplitude error never stays within 1 %; to steady: "
                "within 1 % of its settled value)",
                (
                    "case",
                    "status",
                    "amplitude error [%]",
                    "mean error [N]",
                    "lag [deg]",
                    "lag [ms]",
                    "peak error [%]",
                    "valley error [%]",
                    "THD [%]",
                    "cycles to settle",
                    "cycles to steady",
                    "settled cycles",
                ),
                rows,
            )
        )
    return out


def periodic_report(
    f: Any, out_dir: Path, say: Callable[[str], None], figures: bool = True
) -> tuple[list[Drawn], list[Table], list[str]]:
    """Figures, tables and notes of the stored frequency-response analysis (none if the
    file has no ``/frequency_response``); only the tables with ``figures=False``."""
    payload = read_frequency(f)
    if payload is None:
        return [], [], []
    if not figures:
        return [], tables_of(payload), []
    drawn = []
    studies = list(dict.fromkeys(c["study"] for c in payload["curves"]))
    for study in studies:
        if any(c["point"] == "nominal" for c in payload["curves"] if c["study"] == study):
            say(f"drawing the Bode figure of {study}")
            notes = [
                f"{c['controller']}, {c['amplitude_N']:g} N: "
                f"-3 dB {_num(c['bandwidth_hz'], '.1f')} Hz, "
                f"45 deg {_num(c['f45_hz'], '.1f')} Hz, 90 deg {_num(c['f90_hz'], '.1f')} Hz"
                for c in payload["curves"]
                if c["study"] == study and c["point"] == "nominal"
            ]
            drawn.append(
                save(
                    bode_figure(payload, study),
                    out_dir,
                    f"bode_{study}",
                    f"Bode: study {study}",
                    "Magnitude and lag of the force against "
                    "the commanded sine, measured (markers, per amplitude) and the "
                    "python-control quasi-linear loop at the small amplitude (line; "
                    "dashed: the plain Jacobian loop), per controller.",
                    notes,
                )
            )
        if any(c["point"] != "nominal" for c in payload["curves"] if c["study"] == study):
            say(f"drawing the bandwidth sensitivity of {study}")
            drawn.append(
                save(
                    sensitivity_figure(payload, study),
                    out_dir,
                    f"bandwidth_{study}",
                    f"Bandwidth under mismatch: study {study}",
                    "The -3 dB bandwidth "
                    "(solid) and the 45 deg lag frequency (dotted) against the factor "
                    "on the controller's belief, one key at a time.",
                    [],
                )
            )
    by_study: dict[str, list] = {}
    for r in payload["cyclic"]:
        by_study.setdefault(r["study"], []).append(r)
    for study, runs in by_study.items():
        say(f"drawing the per-cycle figure of {study}")
        kind = runs[0]["reference"]
        drawn.append(
            save(
                cycles_figure(runs, study),
                out_dir,
                f"cycles_{study}",
                f"Per cycle: study {study} ({kind})",
                "Peaks and valleys of the force "
                "against the commanded ones, and the amplitude error and lag of the "
                "fundamental, cycle by cycle.",
                [],
            )
        )
    return drawn, tables_of(payload), []
