"""Writes the format-1 fixtures ``store-v1-lz4.h5`` and ``store-v1-zlib.h5`` (and what the code
that wrote them read back from them, ``store-v1.expected.json``).

Run with the code of format 1 (the store before issue 17, commit 84b410c), from the
repository root: ``python tests/data/make_store_v1.py``. Today's code writes format 2, so
running it again now would not make format-1 files; the files are kept as written then.
``tests/test_store_compat.py`` reads them with today's code and checks every metric, case,
run record and trace against the JSON, bit for bit.

The lz4 file: the smoke study shortened to 0.3 s (5 runs), one of them an error run (a
monkeypatched evaluate raises, also when it is retried), then the spec without its last
beta_e case run over it, so that that run is stale. The zlib file: the same study,
``--codec zlib --traces decimated``.
"""

from __future__ import annotations

import hashlib
import json
import struct
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))

from ehbench import store  # noqa: E402
from ehbench.study import runner  # noqa: E402
from ehbench.study.groups import expand  # noqa: E402
from ehbench.study.runner import RunOptions, run_study  # noqa: E402
from ehbench.study.spec import load_spec  # noqa: E402

SHORT = ["sim.duration=0.3"]


def _hex(v: float) -> str:
    return struct.pack("<d", v).hex()


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest() + f":{a.dtype}:{a.shape}"


def expected(path: Path) -> dict:
    """What format 1's reading API returns for every stored run of ``path``."""
    out: dict = {"table": [], "stale": [], "runs": {}}
    for r in store.read_table(path):
        d = r.to_json()
        d["metrics"] = {k: _hex(v) for k, v in r.metrics.items()}
        out["table"].append(d)
    out["stale"] = [r.run_id for r in store.stale_runs(path)]
    info = store.inspect_output(path)
    assert info is not None
    for rid in sorted(info["runs"]):
        run = store.read_run(path, rid)
        run["metrics"] = {k: _hex(v) for k, v in run["metrics"].items()}
        rec: dict = {"run": run, "case": store.read_case(path, rid)}
        if run["traces"] is not None:
            rec["traces"] = {k: _digest(v) for k, v in store.read_trajectory(path, rid).items()}
        out["runs"][rid] = rec
    out["inspect"] = {k: info[k] for k in ("spec_name", "runs", "index", "stale")}
    return out


def main() -> None:
    smoke = ROOT / "experiments" / "smoke.yaml"
    spec = load_spec(smoke, SHORT)
    cases = expand(spec)
    bad = cases[1].run_id
    real = runner.evaluate

    def failing(case):
        if case.run_id() == bad:
            raise ValueError("boom (fixture error run)")
        return real(case)

    docs = {}
    lz4 = HERE / "store-v1-lz4.h5"
    for p in (lz4, HERE / "store-v1-zlib.h5"):
        p.unlink(missing_ok=True)
        store.checksum.sidecar_path(p).unlink(missing_ok=True)
    runner.evaluate = failing  # the error run fails again when it is retried below
    text = smoke.read_text().replace("{scale: [0.75, 1.25]}", "{scale: [0.75]}")
    assert text != smoke.read_text()
    tmp_spec = HERE / ".smoke-fewer.yaml"
    tmp_spec.write_text(text)
    try:
        run_study(spec, lz4, RunOptions(n_jobs=1))
        run_study(load_spec(tmp_spec, SHORT), lz4, RunOptions(n_jobs=1))
    finally:
        tmp_spec.unlink()
        runner.evaluate = real
    docs[lz4.name] = expected(lz4)
    zl = HERE / "store-v1-zlib.h5"
    opts = RunOptions(n_jobs=1, traces=store.TraceOptions(mode="decimated", codec="zlib"))
    run_study(spec, zl, opts)
    docs[zl.name] = expected(zl)
    for p in (lz4, zl):  # the fixtures are read without a sidecar, as copied files are
        store.checksum.sidecar_path(p).unlink(missing_ok=True)
    (HERE / "store-v1.expected.json").write_text(json.dumps(docs, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
