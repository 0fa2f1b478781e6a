"""Frequency response and cyclic metrics of a results file: what ``ehbench analyse`` and the
report read from the stored traces of the periodic runs.

- Each run of a ``frequency_response`` study (:mod:`ehbench.study.frequency`) is one point:
  the magnitude ``20 log10 |F_1| / |F_d1|`` [dB] and the lag [deg] of the fundamental, one
  least-squares fit over the whole cycles after the settling window
  (:func:`ehbench.sim.cycles.settled_response`).
- The points of one controller, mismatch point and amplitude make a *curve*, the lag
  unwrapped from the lowest frequency. Per curve: the ``-3 dB`` bandwidth (the first
  frequency at which the magnitude falls below -3 dB, interpolated linearly in dB over
  log f between the points around it), the frequencies of 45 and 90 degrees of lag (the
  same on the lag) and the peak magnitude; NaN when the curve does not get there in its
  range. A point whose run did not finish (unstable) is left out of its curve and counted.
- The cross-check: the small-amplitude nominal curves of PID and LSFI against the
  quasi-linear closed loop of :mod:`ehbench.analysis.linear_loop` (python-control) at the
  same amplitude: the deviation in dB and deg per point, judged against `TOL_DB` and
  `TOL_DEG` below the measured bandwidth.
- The per-cycle metrics of every other sine / sine-block run (:mod:`ehbench.sim.cycles`).

:func:`analyse` computes all of it; :func:`store_analysis` writes it to the file's
``/frequency_response`` group (:mod:`ehbench.store.frequency_io`), which the report reads.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ehbench import store
from ehbench.sim.cycles import (
    CYCLIC_KINDS,
    Block,
    blocks_of,
    cycle_table,
    cyclic_summary,
    settled_response,
)
from ehbench.store.frequency_io import read_frequency, write_frequency

BANDWIDTH_DB = -3.0  #: the bandwidth's magnitude [dB]
LAG_LEVELS = (45.0, 90.0)  #: lag frequencies reported [deg]
TOL_DB = 0.5  #: cross-check tolerance on the magnitude [dB], below the bandwidth
TOL_DEG = 5.0  #: ... and on the lag [deg]
NAN = float("nan")


@dataclass(frozen=True)
class Context:
    """What the analysis needs of a results file: the spec's frequency designs and the
    listed case of every run id."""

    designs: list[Any]
    cases: dict[str, Any]
    records: list[Any]


def context(path: Path) -> Context:
    """The stored spec re-expanded (its text and ``--set`` overrides from the file)."""
    from ehbench.study.frequency import designs_of, spec_from_stored
    from ehbench.study.groups import expand

    prov = store.provenance(path)
    spec = spec_from_stored(
        str(prov.get("spec_name", "spec")),
        prov["spec_text"],
        list(prov.get("spec_overrides") or []),
    )
    cases = {sc.run_id: sc.case for sc in expand(spec)}
    return Context(designs_of(spec), cases, store.read_table(path))


def crossing(freqs: np.ndarray, y: np.ndarray, level: float, falling: bool) -> float:
    """First frequency at which y passes ``level`` (falling below, or rising above), linear
    in y over log f between the two points around it; NaN if it never does."""
    s = (y < level) if falling else (y > level)
    hits = np.flatnonzero(s)
    if hits.size == 0:
        return NAN
    k = int(hits[0])
    if k == 0:
        return float(freqs[0])
    lf0, lf1 = math.log(freqs[k - 1]), math.log(freqs[k])
    frac = (level - y[k - 1]) / (y[k] - y[k - 1])
    return float(math.exp(lf0 + frac * (lf1 - lf0)))


def curve_summary(freqs: np.ndarray, mag_db: np.ndarray, lag_deg: np.ndarray) -> dict[str, float]:
    """Bandwidth, 45 and 90 degree lag frequencies [Hz] and peak magnitude [dB] of a curve."""
    out = {"bandwidth_hz": crossing(freqs, mag_db, BANDWIDTH_DB, falling=True)}
    for lvl in LAG_LEVELS:
        out[f"f{lvl:g}_hz"] = crossing(freqs, lag_deg, lvl, falling=False)
    out["peak_db"] = float(np.max(mag_db)) if mag_db.size else NAN
    out["peak_hz"] = float(freqs[int(np.argmax(mag_db))]) if mag_db.size else NAN
    return out


def unwrap_lag(lag_deg: np.ndarray) -> np.ndarray:
    """Lag [deg] unwrapped along the curve (from the lowest frequency's branch)."""
    return np.degrees(np.unwrap(np.radians(np.asarray(lag_deg, dtype=float))))


def _points(path: Any, ctx: Context) -> list[dict[str, Any]]:
    out = []
    for d in ctx.designs:
        keys = [k for k, _ in d.mismatch]
        names = {factors: name for factors, name in d.points()}
        for r in [r for r in ctx.records if r.study == d.study and r.run_id in ctx.cases]:
            case = ctx.cases[r.run_id]
            ref = case.reference
            factors = tuple(float(r.given.get(k, {}).get("scale", 1.0)) for k in keys)
            p = {
                "study": d.study,
                "run_id": r.run_id,
                "controller": case.controller_kind,
                "point": names.get(factors, "nominal"),
                "amplitude_N": ref.amplitude,
                "frequency_hz": ref.frequency,
                "status": r.status,
                "magnitude_db": NAN,
                "lag_deg": NAN,
                "cycles": 0.0,
                "thd_pct": NAN,
            }
            try:  # a run stored without traces (--traces none) has no point
                tr = store.read_trajectory(path, r.run_id) if r.status == "ok" else None
            except store.ResultsError:
                tr, p["status"] = None, "no traces"
            if tr is not None:
                res = settled_response(
                    tr["t"],
                    tr["F"],
                    tr["F_d"],
                    Block(ref.t0, ref.frequency, ref.offset, ref.amplitude, None),
                    d.settle,
                    d.settle_cycles,
                )
                p.update(
                    magnitude_db=20.0 * math.log10(res["amplitude_ratio"]),
                    lag_deg=res["phase_lag_deg"],
                    cycles=res["cycles"],
                    thd_pct=res["thd_pct"],
                )
            out.append(p)
    return out


def _curves(points: list[dict[str, Any]]) -> list[dict[str, Any]]:
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for p in points:
        groups[(p["study"], p["controller"], p["point"], p["amplitude_N"])].append(p)
    out = []
    for (study, ctl, point, amp), pts in groups.items():
        pts = sorted(pts, key=lambda p: p["frequency_hz"])
        ok = [p for p in pts if p["status"] == "ok" and math.isfinite(p["magnitude_db"])]
        f = np.array([p["frequency_hz"] for p in ok])
        mag = np.array([p["magnitude_db"] for p in ok])
        lag = unwrap_lag(np.array([p["lag_deg"] for p in ok]))
        for p, v in zip(ok, lag, strict=True):
            p["lag_deg"] = float(v)
        out.append(
            {
                "study": study,
                "controller": ctl,
                "point": point,
                "amplitude_N": amp,
                "frequencies_hz": f.tolist(),
                "magnitude_db": mag.tolist(),
                "lag_deg": lag.tolist(),
                "failed": len(pts) - len(ok),
                "f_min_hz": pts[0]["frequency_hz"],
                "f_max_hz": pts[-1]["frequency_hz"],
                **curve_summary(f, mag, lag),
            }
        )
    return out


def cross_checks(
    ctx: Context, curves: list[dict[str, Any]], n_dense: int = 40
) -> list[dict[str, Any]]:
    """The nominal small-amplitude curve of each linear controller against its quasi-linear
    closed loop (deviations per point, and a dense linear curve for the figure)."""
    from ehbench.analysis.linear_loop import LINEAR_KINDS, closed_loop_response

    out: list[dict[str, Any]] = []
    for c in curves:
        if (
            c["controller"] not in LINEAR_KINDS
            or c["point"] != "nominal"
            or not c["frequencies_hz"]
        ):
            continue
        if any(x["controller"] == c["controller"] for x in out):  # the first study only
            continue
        amps = [
            x["amplitude_N"]
            for x in curves
            if x["study"] == c["study"]
            and x["controller"] == c["controller"]
            and x["point"] == "nominal"
        ]
        if c["amplitude_N"] != min(amps):
            continue
        case = next(
            ctx.cases[r.run_id]
            for r in ctx.records
            if r.study == c["study"]
            and r.run_id in ctx.cases
            and ctx.cases[r.run_id].controller_kind == c["controller"]
        )
        f = np.array(c["frequencies_hz"])
        mean = case.reference.offset
        mag_l, lag_l = closed_loop_response(case, mean, f, c["amplitude_N"])
        dense = np.geomspace(c["f_min_hz"], c["f_max_hz"], n_dense)
        dmag, dlag = closed_loop_response(case, mean, dense, c["amplitude_N"])
        jmag, jlag = closed_loop_response(case, mean, dense)
        jmag_p, jlag_p = closed_loop_response(case, mean, f)
        d_db = np.array(c["magnitude_db"]) - mag_l
        d_deg = np.array(c["lag_deg"]) - lag_l
        below = f < c["bandwidth_hz"] if math.isfinite(c["bandwidth_hz"]) else np.ones(f.size, bool)
        out.append(
            {
                "study": c["study"],
                "controller": c["controller"],
                "amplitude_N": c["amplitude_N"],
                "frequencies_hz": f.tolist(),
                "deviation_db": d_db.tolist(),
                "deviation_deg": d_deg.tolist(),
                "jacobian_deviation_db": (np.array(c["magnitude_db"]) - jmag_p).tolist(),
                "jacobian_deviation_deg": (np.array(c["lag_deg"]) - jlag_p).tolist(),
                "dense_hz": dense.tolist(),
                "linear_db": dmag.tolist(),
                "linear_lag_deg": dlag.tolist(),
                "jacobian_db": jmag.tolist(),
                "jacobian_lag_deg": jlag.tolist(),
                "max_db_below_bw": float(np.max(np.abs(d_db[below]))) if below.any() else NAN,
                "max_deg_below_bw": float(np.max(np.abs(d_deg[below]))) if below.any() else NAN,
                "tol_db": TOL_DB,
                "tol_deg": TOL_DEG,
                "within": bool(
                    np.all(np.abs(d_db[below]) <= TOL_DB)
                    and np.all(np.abs(d_deg[below]) <= TOL_DEG)
                ),
                "outside_hz": f[below][
                    (np.abs(d_db[below]) > TOL_DB) | (np.abs(d_deg[below]) > TOL_DEG)
                ].tolist(),
            }
        )
    return out


def cyclic_runs(path: Any, ctx: Context) -> list[dict[str, Any]]:
    """Per-cycle rows and run summaries of every sine / sine-block run outside the
    frequency-response studies."""
    fr = {d.study for d in ctx.designs}
    out = []
    for r in ctx.records:
        case = ctx.cases.get(r.run_id)  # None: a run the stored spec no longer expands to
        if case is None or r.study in fr or case.reference_kind not in CYCLIC_KINDS:
            continue
        blocks = blocks_of(case.reference_kind, case.reference)
        row: dict[str, Any] = {
            "study": r.study,
            "run_id": r.run_id,
            "label": r.label,
            "controller": case.controller_kind,
            "status": r.status,
            "reference": case.reference_kind,
            "cycles": [],
            "summary": {},
        }
        try:
            tr = store.read_trajectory(path, r.run_id)
        except store.ResultsError:
            out.append(row)
            continue
        rows = cycle_table(tr["t"], tr["F"], tr["F_d"], blocks)
        row["cycles"] = rows
        row["summary"] = cyclic_summary(tr["t"], tr["F"], tr["F_d"], blocks, rows)
        out.append(row)
    return out


def analyse(path: str | Path) -> dict[str, Any] | None:
    """Points, curves, cross-checks and cyclic runs of a results file; None if it has
    neither a frequency-response study nor a sine run."""
    from threadpoolctl import threadpool_limits

    path = Path(path)
    if "sine" not in str(store.provenance(path).get("spec_text", "")):
        return None  # no sine, sine_blocks or frequency_response anywhere: skip the expansion
    ctx = context(path)
    # small least-squares fits and matrix exponentials: BLAS threads only cost (5x here)
    with threadpool_limits(limits=1), store.open_results(path) as f:
        points = _points(f, ctx)
        curves = _curves(points)
        checks = cross_checks(ctx, curves) if curves else []
        cyclic = cyclic_runs(f, ctx)
    if not points and not cyclic:
        return None
    return {"points": points, "curves": curves, "cross_checks": checks, "cyclic": cyclic}


def store_analysis(path: str | Path) -> dict[str, Any] | None:
    """:func:`analyse` and write it to ``/frequency_response`` (under the output's lock)."""
    payload = analyse(path)
    if payload is not None:
        with store.lock(Path(path)):
            write_frequency(Path(path), payload)
    return payload


def stored_or_fresh(path: str | Path) -> dict[str, Any] | None:
    """The stored analysis, or a fresh one (not written) if the file has none."""
    got = read_frequency(path)
    return got if got is not None else analyse(path)


def _hz(x: Any) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.1f}"


def format_frequency(payload: dict[str, Any]) -> str:
    """Plain-text tables: bandwidths per curve, cross-checks, cyclic summaries."""
    lines = []
    if payload["curves"]:
        lines.append(
            "frequency response (-3 dB bandwidth, 45/90 deg lag frequencies [Hz]; "
            "'-': not reached in range)"
        )
        lines.append(
            f"{'study':10} {'ctl':5} {'point':14} {'amp N':>7} {'bw':>6} {'f45':>6} "
            f"{'f90':>6} {'peak dB':>8} {'failed':>6}"
        )
        for c in payload["curves"]:
            lines.append(
                f"{c['study']:10} {c['controller']:5} {c['point']:14} "
                f"{c['amplitude_N']:7.0f} {_hz(c['bandwidth_hz']):>6} "
                f"{_hz(c['f45_hz']):>6} {_hz(c['f90_hz']):>6} "
                f"{c['peak_db'] if c['peak_db'] is not None else float('nan'):8.2f} "
                f"{c['failed']:6d}"
            )
    for x in payload["cross_checks"]:
        lines.append("")
        lines.append(
            f"cross-check {x['controller']} at {x['amplitude_N']:g} N vs python-control "
            f"quasi-linear loop (tolerance {x['tol_db']} dB, {x['tol_deg']} deg below "
            f"the bandwidth): max {x['max_db_below_bw']:.3f} dB, "
            f"{x['max_deg_below_bw']:.2f} deg; "
            f"{'within' if x['within'] else 'outside at ' + str(x['outside_hz'])}"
        )
        for f, a, b, ja, jb in zip(
            x["frequencies_hz"],
            x["deviation_db"],
            x["deviation_deg"],
            x["jacobian_deviation_db"],
            x["jacobian_deviation_deg"],
            strict=True,
        ):
            lines.append(
                f"  {f:7.2f} Hz  {a:+7.3f} dB {b:+7.2f} deg   (plain Jacobian loop "
                f"{ja:+7.3f} dB {jb:+7.2f} deg)"
            )
    if payload["cyclic"]:
        lines.append("")
        lines.append("cyclic runs (over the settled cycles)")
        lines.append(
            f"{'label':18} {'amp err %':>9} {'mean err N':>10} {'lag deg':>8} "
            f"{'lag ms':>7} {'peak %':>7} {'valley %':>8} {'THD %':>6} "
            f"{'to settle':>9} {'to steady':>9}"
        )
        for r in payload["cyclic"]:
            s = r["summary"]

            def g(k: str, fmt: str, s: dict = s) -> str:
                v = s.get(k)
                return "-" if v is None or not math.isfinite(v) else format(v, fmt)

            lines.append(
                f"{r['label'][:18]:18} {g('amplitude_error_pct', '+.2f'):>9} "
                f"{g('mean_error_N', '+.1f'):>10} {g('phase_lag_deg', '.2f'):>8} "
                f"{g('phase_lag_ms', '.2f'):>7} {g('peak_error_pct', '+.2f'):>7} "
                f"{g('valley_error_pct', '+.2f'):>8} {g('thd_pct', '.2f'):>6} "
                f"{g('cycles_to_settle', '.0f'):>9} {g('cycles_to_steady', '.0f'):>9}"
            )
    return "\n".join(lines)
