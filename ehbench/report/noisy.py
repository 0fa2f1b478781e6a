"""The report's claims under sensor noise: per claim set with ``*_noisy`` groups, each claim's
noise-free verdict, its verdict on the noisy ensemble mean and "k of N seeds" side by side,
and the ensemble metrics of every noisy family (ensemble mean, spread over the seeds,
jitter). Markdown for ``claims.md`` and HTML for the page, from the same rows
(``docs/report.md``; definitions in ``docs/metrics.md`` and ``docs/claims.md``)."""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ehbench.analysis import claims as cl
from ehbench.analysis.claims.noisy import NoisyClaim, evaluate_noisy, noisy_sets
from ehbench.analysis.ensemble import Ensemble, ensembles
from ehbench.store import RunRecord

NOISE_TITLE = "Claims under sensor noise"
NOISE_NOTE = (
    "The claim groups again on noisy sensors (groups named *_noisy, every case over N noise "
    "seeds). 'noisy mean': the claim decided on the metrics of the ensemble-mean force of "
    "the seeds; 'per seed': on how many seeds, each judged alone, it holds. Same checks and "
    "thresholds as the noise-free claims (docs/claims.md, docs/metrics.md)."
)
NOISE_HEADER = ("id", "claim", "noise-free", "noisy mean", "per seed", "numbers (noisy mean)")
ENSEMBLE_TITLE = "Ensemble metrics of the noisy groups"
ENSEMBLE_HEADER = (
    "group", "case", "verdict (mean)", "overshoot % mean", "overshoot % seeds min/med/max",
    "lag ms mean", "lag ms seeds min/med/max", "jitter rms N", "jitter p-p N",
)  # fmt: skip
VERDICT_CLASS = {True: "holds", False: "fails", None: "undecided"}


def judge_noisy(
    f: Any,
    records: Sequence[RunRecord],
    infos: Mapping[str, cl.CaseInfo],
    sets: Mapping[str, cl.Evidence],
    onset: Mapping[str, Any] | None = None,
) -> tuple[list[Ensemble], dict[str, list[NoisyClaim]]]:
    """The ensembles of the seeded runs and the noisy claim verdicts ([] and {} if none)."""
    ens = ensembles(records, f)
    if not ens:
        return [], {}
    return ens, evaluate_noisy(noisy_sets(records, ens, infos, sets), onset)


def _title(suffix: str) -> str:
    """'Claims under sensor noise (groups *_alt_noisy against *_alt)'."""
    against = f"*{suffix}" if suffix else "the plain groups"
    return f"{NOISE_TITLE} (groups *{suffix}_noisy against {against})"


def noise_rows(
    free: Sequence[cl.ClaimResult], noisy: Sequence[NoisyClaim]
) -> tuple[tuple[str, ...], ...]:
    """One row per claim: id, claim, noise-free verdict, noisy-mean verdict, k of N, numbers."""
    by_id = {r.id: r for r in free}
    rows = []
    for c in noisy:
        f = by_id.get(c.id)
        rows.append((c.id, c.mean.claim, f.verdict if f else "-", c.mean.verdict,
                     c.seeds_text(), c.mean.detail))  # fmt: skip
    return tuple(rows)


def _rng(v: tuple[float, float, float], scale: float = 1.0) -> str:
    return "/".join("-" if not math.isfinite(x) else f"{x * scale:.3g}" for x in v)


def _num(v: float, scale: float = 1.0) -> str:
    return "-" if not math.isfinite(v) else f"{v * scale:.3g}"


def ensemble_rows(ens: Sequence[Ensemble]) -> tuple[tuple[str, ...], ...]:
    """One row per noisy family: its metrics on the mean, their spread, the jitter."""
    rows = []
    for e in ens:
        m, s, label = e.record.metrics, e.spread, e.record.label
        case = label.split(": ", 1)[1] if ": " in label else label
        rows.append((
            e.record.study, f"{case} ({len(e.family.runs)} seeds)", e.record.verdict,
            _num(m.get("overshoot_pct", math.nan)), _rng(s["overshoot_pct"]),
            _num(m.get("lag_s", math.nan), 1e3), _rng(s["lag_s"], 1e3),
            _num(e.jitter["jitter_rms_N"]), _num(e.jitter["jitter_p2p_N"]),
        ))  # fmt: skip
    return tuple(rows)


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    def cell(s: str) -> str:
        return str(s).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def noise_markdown(
    free: Mapping[str, Sequence[cl.ClaimResult]],
    noisy: Mapping[str, Sequence[NoisyClaim]],
    ens: Sequence[Ensemble],
) -> str:
    """The claims.md section ('' without noisy groups)."""
    if not noisy:
        return ""
    parts = [f"## {NOISE_TITLE}", "", NOISE_NOTE, ""]
    for suffix, claims in noisy.items():
        n_mean = sum(c.mean.holds is True for c in claims)
        rows = noise_rows(free.get(suffix, ()), claims)
        title = f"### {_title(suffix)}: {n_mean} of {len(claims)} hold on the mean"
        parts += [title, "", _md_table(NOISE_HEADER, rows), ""]
    parts += [f"### {ENSEMBLE_TITLE}", "", _md_table(ENSEMBLE_HEADER, ensemble_rows(ens)), ""]
    return "\n".join(parts)


def _esc(v: Any) -> str:
    return html.escape(str(v), quote=True)


def noise_html(
    free: Mapping[str, Sequence[cl.ClaimResult]],
    noisy: Mapping[str, Sequence[NoisyClaim]],
    ens: Sequence[Ensemble],
) -> str:
    """The page's section ('' without noisy groups)."""
    if not noisy:
        return ""
    parts = [f'<h3 id="noise">{_esc(NOISE_TITLE)}</h3><p class="muted">{_esc(NOISE_NOTE)}</p>']
    for suffix, claims in noisy.items():
        n_mean = sum(c.mean.holds is True for c in claims)
        by_id = {r.id: r for r in free.get(suffix, ())}
        head = "".join(f"<th>{_esc(h)}</th>" for h in NOISE_HEADER)
        rows = []
        for c, row in zip(claims, noise_rows(free.get(suffix, ()), claims), strict=True):
            f = by_id.get(c.id)
            k_cls = "holds" if c.k == c.n else "fails" if c.k == 0 else "undecided"
            cells = [
                f"<td>{_esc(row[0])}</td><td>{_esc(row[1])}</td>",
                f'<td class="{VERDICT_CLASS[f.holds if f else None]}">{_esc(row[2])}</td>',
                f'<td class="{VERDICT_CLASS[c.mean.holds]}">{_esc(row[3])}</td>',
                f'<td class="{k_cls}">{_esc(row[4])}</td><td>{_esc(row[5])}</td>',
            ]
            rows.append(f'<tr id="noise{_esc(c.id + suffix)}">{"".join(cells)}</tr>')
        parts.append(
            f"<h4>{_esc(_title(suffix))}: {n_mean} of {len(claims)} hold on the mean</h4>"
            f'<div class="scroll"><table><tr>{head}</tr>{"".join(rows)}</table></div>'
        )
    head = "".join(f"<th>{_esc(h)}</th>" for h in ENSEMBLE_HEADER)
    body = "".join(
        "<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in row) + "</tr>" for row in ensemble_rows(ens)
    )
    parts.append(
        f"<details><summary>{_esc(ENSEMBLE_TITLE)} ({len(ens)} families)</summary>"
        f'<div class="scroll"><table><tr>{head}</tr>{body}</table></div></details>'
    )
    return "\n".join(parts)


# --- the figure: the nominal NLC's seeds, their ensemble mean and the noise-free run ---

FIGURE_CAPTION = (
    "True force of the nominal NLC around the application of the step: each noise seed "
    "(thin), their ensemble mean (thick) and the noise-free run (dashed). The lower panel "
    "shows each against the noise-free run: the seeds' jitter, and what the mean keeps of it."
)


def noise_figures(
    f: Any,
    ens: Sequence[Ensemble],
    sets: Mapping[str, cl.Evidence],
    out_dir: Any,
) -> list[Any]:
    """One figure per noisy claim set whose nominal NLC family and noise-free nominal run are
    both in the file (``ehbench.report.drawing.Drawn`` items)."""
    from matplotlib.figure import Figure

    from ehbench import store
    from ehbench.analysis.case import apply_event
    from ehbench.analysis.claims.noisy import parse_noisy
    from ehbench.report.drawing import save

    out = []
    for suffix, ev in sets.items():
        nom = cl.nominal_or_none(ev)
        fam = next(
            (e for e in ens if parse_noisy(e.record.study) == ("comparison", suffix)
             and e.record.controller == "nlc"),
            None,
        )  # fmt: skip
        if nom is None or fam is None or fam.record.status != "ok":
            continue
        free = store.read_trajectory(f, nom.run_id)
        event = apply_event(store.read_case(f, nom.run_id))
        seeds = [store.read_trajectory(f, r.run_id) for r in fam.family.runs]
        n = min(len(free["t"]), *(len(s["t"]) for s in seeds))
        t = free["t"][:n]
        lo = event.t0 - event.half_width if event is not None else t[0]
        hi = lo + 0.25 if event is not None else t[-1]
        w = (t >= lo) & (t <= hi)
        F = np.stack([s["F"][:n] for s in seeds])
        mean = F.mean(axis=0)
        fig = Figure(figsize=(8, 6), layout="constrained")
        a1, a2 = fig.subplots(2, 1, sharex=True)
        for k in range(F.shape[0]):
            a1.plot(t[w], F[k, w] / 1e3, lw=0.5, color="0.6", label="seeds" if k == 0 else None)
            a2.plot(t[w], F[k, w] - free["F"][:n][w], lw=0.5, color="0.6")
        a1.plot(t[w], mean[w] / 1e3, lw=1.6, color="C0", label=f"mean of {F.shape[0]} seeds")
        a1.plot(t[w], free["F"][:n][w] / 1e3, "--", lw=1.2, color="k", label="noise-free")
        a1.plot(t[w], free["F_d"][:n][w] / 1e3, ":", lw=1.0, color="C3", label="reference")
        a2.plot(t[w], mean[w] - free["F"][:n][w], lw=1.4, color="C0")
        a1.set_ylabel("F [kN]")
        a2.set_ylabel("F - F(noise-free) [N]")
        a2.set_xlabel("t [s]")
        a1.legend(loc="lower right", fontsize=8)
        jit = fam.jitter.get("jitter_rms_N", float("nan"))
        tag = f"*{suffix}_noisy" if suffix else "*_noisy"
        title = f"Sensor noise: the nominal NLC over {F.shape[0]} seeds ({tag})"
        fig.suptitle(title)
        notes = (
            f"overshoot: noise-free {nom.metrics['overshoot_pct']:.3g} %, ensemble mean "
            f"{fam.record.metrics['overshoot_pct']:.3g} %, seeds "
            f"{_rng(fam.spread['overshoot_pct'])} % (min/median/max); jitter {jit:.3g} N rms",
        )
        out.append(save(fig, out_dir, f"noise_nominal{suffix}", title, FIGURE_CAPTION, notes))
    return out
