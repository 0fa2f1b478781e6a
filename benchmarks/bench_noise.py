"""The whole robustness study with its sensor-noise groups (issue 21): wall time of
``ehbench run experiments/robustness.yaml -j 2`` in a fresh process into an empty file
(interpreter, imports, worker start and the numba cache load included), against the same
spec without its ``*_noisy`` groups; and the time to form the noisy families' ensembles and
judge the claims on them (what the report adds). Printed, not asserted; the goal is under a
minute on two cores for the whole study. The load average is printed with the figures.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
SPEC = ROOT / "experiments" / "robustness.yaml"


def _run(spec: Path, out: Path, jobs: int = 2) -> float:
    """Wall time of ``ehbench run SPEC -o OUT -j JOBS`` in a fresh process [s]."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", "import sys; from ehbench.cli import main; sys.exit(main())",
           "run", str(spec), "-o", str(out), "-j", str(jobs), "--quiet"]  # fmt: skip
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(done.stderr or done.stdout)
    return wall


def _judge(out: Path) -> tuple[float, int]:
    """Seconds to read the file, form the ensembles and judge the noisy claims; families."""
    sys.path.insert(0, str(ROOT))
    from ehbench import store
    from ehbench.analysis import claims as cl
    from ehbench.report.noisy import judge_noisy

    t0 = time.perf_counter()
    with store.opened(out) as f:
        recs = store.read_table(f)
        infos = {r.run_id: cl.CaseInfo.from_case(store.read_case(f, r.run_id)) for r in recs}
        ens, _ = judge_noisy(f, recs, infos, cl.split_sets(recs, infos))
    return time.perf_counter() - t0, len(ens)


def main() -> None:
    doc = yaml.safe_load(SPEC.read_text())
    n_noisy = sum(1 for g in doc["groups"] if g.endswith("_noisy"))
    with tempfile.TemporaryDirectory() as tmp:
        plain = Path(tmp) / "plain.yaml"
        doc["groups"] = {k: v for k, v in doc["groups"].items() if not k.endswith("_noisy")}
        plain.write_text(yaml.safe_dump(doc, sort_keys=False))
        t_plain = _run(plain, Path(tmp) / "plain.h5")
        out = Path(tmp) / "robustness.h5"
        t_all = _run(SPEC, out)
        from ehbench import store

        n_runs = len({r.run_id for r in store.read_table(out)})
        t_judge, n_fam = _judge(out)
    load = os.getloadavg()[0]
    print(f"robustness study, -j 2, fresh process, load {load:.2f}:")
    print(f"  without the {n_noisy} *_noisy groups: {t_plain:.1f} s")
    print(f"  whole study ({n_runs} unique runs, noisy groups included): {t_all:.1f} s "
          f"(goal: < 60 s)")  # fmt: skip
    print(f"  ensembles of {n_fam} families and the noisy claims: {t_judge:.2f} s")


if __name__ == "__main__":
    main()
