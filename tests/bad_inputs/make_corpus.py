"""Regenerate the bad-input corpus of tests/test_bad_inputs.py (run from the repository root:
``python tests/bad_inputs/make_corpus.py``): the specs and baselines below, and small damaged
results files made by running a tiny spec and zeroing or cutting bytes. The expected
messages in index.yaml were recorded from the CLI and reviewed one by one; this script does
not write them."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
EHBENCH = [sys.executable, "-c", "from ehbench.cli import main; main()"]
GOOD = """name: tiny
rig: {preset: paper}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.01 s, t_off: 0.03 s, T: 0.005 s}
sim: {Ts: 1 ms, duration: 0.04 s}
"""
SPECS = {
    "syntax_unclosed.yaml": GOOD + "groups: {a: {vary: {controller.k_o: [1, 2}}\n",
    "syntax_tab.yaml": GOOD + "groups:\n\tko: {}\n",
    "syntax_colon.yaml": "name: x: y\n",
    "empty.yaml": "",
    "comment_only.yaml": "# nothing here\n",
    "top_list.yaml": "- name: x\n",
    "top_scalar.yaml": "just a string\n",
    "dup_top.yaml": GOOD + "name: again\n",
    "dup_nested.yaml": GOOD.replace("rig: {preset: paper}", "rig: {preset: paper, preset: ideal}"),
    "unknown_top.yaml": GOOD + "grups: {}\n",
    "unknown_rig_key.yaml": GOOD.replace("{preset: paper}", "{preset: paper, pump: {}}"),
    "unit_k_o_kg.yaml": GOOD.replace("750 1/s", "750 kg"),
    "unit_Ts_m.yaml": GOOD.replace("Ts: 1 ms", "Ts: 1 m"),
    "unit_garbage.yaml": GOOD.replace("750 1/s", "fast"),
    "range_Ts_negative.yaml": GOOD.replace("Ts: 1 ms", "Ts: -1 ms"),
    "range_duration_zero.yaml": GOOD.replace("duration: 0.04 s", "duration: 0"),
    "range_p_R_above_p_S.yaml": GOOD.replace(
        "{preset: paper}", "{preset: paper, supply: {p_R: 30 MPa}}"
    ),
    "type_substeps_float.yaml": GOOD.replace("duration: 0.04 s", "duration: 0.04 s, substeps: 2.5"),
    "type_k_o_list.yaml": GOOD.replace("750 1/s", "[1, 2]"),
    "type_bool_number.yaml": GOOD.replace("750 1/s", "true"),
    "type_rig_scalar.yaml": GOOD.replace("rig: {preset: paper}", "rig: 3"),
    "kind_controller.yaml": GOOD.replace("kind: nlc", "kind: pidd"),
    "kind_reference.yaml": GOOD.replace("kind: pulse", "kind: ramp"),
    "preset_unknown.yaml": GOOD.replace("preset: paper", "preset: papr"),
    "name_empty.yaml": GOOD.replace("name: tiny", "name: ''"),
    "groups_empty.yaml": GOOD + "groups: {}\n",
    "groups_list.yaml": GOOD + "groups: [a, b]\n",
    "group_unknown_key.yaml": GOOD + "groups:\n  a: {vary: {controller.k_o: [1]}, sweep: 3}\n",
    "group_bad_mode.yaml": GOOD + "groups:\n  a: {mode: spiral, vary: {controller.k_o: [1]}}\n",
    "group_empty_list.yaml": GOOD + "groups:\n  a: {vary: {controller.k_o: []}}\n",
    "group_zip_lengths.yaml": GOOD
    + "groups:\n  a:\n    mode: zip\n    vary: {controller.k_o: [1, 2], sim.Ts: [1 ms]}\n",
    "group_bad_key.yaml": GOOD + "groups:\n  a: {vary: {plant.k_o: [1]}}\n",
    "huge_grid.yaml": GOOD
    + "groups:\n  big:\n    vary:\n"
    + "".join(
        f"      {k}: {{scale: [{', '.join(['1'] * 100)}]}}\n"
        for k in ("controller.k_o", "controller.model.beta_e", "rig.specimen.K_s", "sim.Ts")
    ),  # fmt: skip
    "huge_sobol.yaml": GOOD
    + "groups:\n  s:\n    kind: sensitivity\n    method: sobol\n    n: 8388608\n    seed: 1\n"
    "    bounds:\n      controller.k_o: [500, 1000]\n"
    "      controller.model.beta_e: {scale: [0.8, 1.2]}\n",
    "huge_monte_carlo.yaml": GOOD
    + "groups:\n  mc:\n    kind: monte_carlo\n    n: 100000000\n    seed: 1\n"
    "    sample:\n      controller.k_o: {dist: uniform, low: 500, high: 1000}\n",
    "mc_missing_n.yaml": GOOD + "groups:\n  mc:\n    kind: monte_carlo\n    seed: 1\n"
    "    sample:\n      controller.k_o: {dist: uniform, low: 500, high: 1000}\n",
    "mc_bad_dist.yaml": GOOD + "groups:\n  mc:\n    kind: monte_carlo\n    n: 4\n    seed: 1\n"
    "    sample:\n      controller.k_o: {dist: cauchy, low: 500, high: 1000}\n",
    "sobol_n_not_pow2.yaml": GOOD
    + "groups:\n  s:\n    kind: sensitivity\n    method: sobol\n    n: 100\n    seed: 1\n"
    "    bounds:\n      controller.k_o: [500, 1000]\n",
    "sampled_bad_metric.yaml": GOOD
    + "groups:\n  mc:\n    kind: monte_carlo\n    n: 4\n    seed: 1\n    metrics: [speed]\n"
    "    sample:\n      controller.k_o: {dist: uniform, low: 500, high: 1000}\n",
    "model_from_missing_file.yaml": GOOD.replace(
        "k_o: 750 1/s}", "k_o: 750 1/s, model: {from_file: nowhere.model.yaml}}"
    ),
    # periodic references and the frequency_response kind (docs/spec-format.md)
    "fr_above_nyquist.yaml": (
        "name: fr_nyquist\n"
        "rig: {preset: paper}\n"
        "controller: {kind: pid}\n"
        "reference: {kind: sine, offset: 4 kN, amplitude: 200 N, frequency: 10 Hz}\n"
        "sim: {Ts: 1 ms, duration: 0.5 s}\n"
        "groups:\n"
        "  response:\n"
        "    kind: frequency_response\n"
        "    frequencies: [10 Hz, 100 Hz, 600 Hz]\n"
        "    amplitudes: [200 N]\n"
    ),
    "sine_few_samples.yaml": (
        "name: sine_few\n"
        "rig: {preset: paper}\n"
        "controller: {kind: nlc}\n"
        "reference: {kind: sine, offset: 4 kN, amplitude: 3 kN, frequency: 250 Hz}\n"
        "sim: {Ts: 1 ms, duration: 0.5 s}\n"
    ),
    "blocks_short_cycles.yaml": (
        "name: blocks_short\n"
        "rig: {preset: paper}\n"
        "controller: {kind: nlc}\n"
        "reference: {kind: sine_blocks, offset: 4 kN, amplitudes: [1 kN, 3 kN], "
        "cycles: [6, 1], frequency: 10 Hz}\n"
        "sim: {Ts: 1 ms, duration: 1 s}\n"
    ),
}


def _tiny_results(tmp: Path) -> Path:
    spec = tmp / "tiny.yaml"
    spec.write_text(GOOD + "groups:\n  ko: {vary: {controller.k_o: [500, 750]}}\n")
    out = tmp / "good.h5"
    cmd = [*EHBENCH, "run", str(spec), "-o", str(out), "-j", "1",
           "--traces", "none"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    return out


def _zeroed(data: bytes, start: int, n: int) -> bytes:
    b = bytearray(data)
    b[start : start + n] = bytes(n)
    return bytes(b)


def main() -> None:
    for name, text in SPECS.items():
        (HERE / name).write_text(text)
    tmp = HERE / "_build"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    good = _tiny_results(tmp)
    data, side = good.read_bytes(), good.with_name("good.h5.sum").read_text()
    heaps = [m.start() for m in re.finditer(b"GCOL", data)]
    last = heaps[-1]  # the root attributes' heap (written last)
    damaged = {
        "heap_signature.h5": _zeroed(data, last, 8),
        "heap_free_space.h5": _zeroed(data, last + 16, 32),  # libhdf5 loops forever on it
        "truncated.h5": data[: len(data) // 2],
        "superblock_zeroed.h5": _zeroed(data, 0, 64),
    }
    for name, blob in damaged.items():
        (HERE / name).write_bytes(blob)
        (HERE / f"sum_{name}").write_bytes(blob)
        (HERE / f"sum_{name}.sum").write_text(side)  # the sidecar of the undamaged file
    (HERE / "good.h5").write_bytes(data)
    (HERE / "good.h5.sum").write_text(side)
    (HERE / "bad_sidecar.h5").write_bytes(data)
    (HERE / "bad_sidecar.h5.sum").write_text('{"algorithm": "md5"}\n')
    (HERE / "text_as_results.h5").write_text("not HDF5\n")
    (HERE / "binary_spec.yaml").write_bytes(bytes(range(256)) * 4)
    (HERE / "results_as_spec.h5").write_bytes(data)
    (HERE / "good.yaml").write_text(GOOD)
    journal = good.with_name("good.h5.journal")
    subprocess.run([sys.executable, "-c", _JOURNAL, str(good)], check=True)
    shutil.copyfile(journal, HERE / "only_journal.h5.journal")
    _baselines(tmp, good)
    shutil.rmtree(tmp)


_JOURNAL = """
import sys
from pathlib import Path
from ehbench.store import Journal, RunResult
from ehbench.sim.metrics import ALL_METRIC_KEYS
j = Journal.create(Path(sys.argv[1]), {"spec_name": "tiny"})
for k in range(3):
    j.append(RunResult(f"{k:016x}", "ok", "", (1.0,) * len(ALL_METRIC_KEYS), 3, 3, 1e-3, 0.1))
j.close()
"""


def _baselines(tmp: Path, good: Path) -> None:
    ok = tmp / "tiny.json"
    subprocess.run([*EHBENCH, "baseline", "update", str(good),
                    "--baseline", str(ok)], check=True, capture_output=True)  # fmt: skip
    doc = json.loads(ok.read_text())
    (HERE / "baseline_syntax.json").write_text(ok.read_text()[:-40])
    (HERE / "baseline_not_ours.json").write_text(json.dumps({"format": "something else"}))
    (HERE / "baseline_list.json").write_text("[1, 2, 3]\n")
    bad_tol = {**doc, "tolerances": {**doc["tolerances"], "default": "tight"}}
    (HERE / "baseline_bad_tolerance.json").write_text(json.dumps(bad_tol, indent=1))
    no_runs = {k: v for k, v in doc.items() if k != "runs"}
    (HERE / "baseline_no_runs.json").write_text(json.dumps(no_runs, indent=1))


if __name__ == "__main__":
    main()
