"""The bad-input corpus (tests/bad_inputs/index.yaml): every entry is one `ehbench` command on
a bad spec, output path, results file or baseline; it must exit 2 with one line on stderr,
exactly the expected message, nothing on stdout, and write nothing (issue 16).

The inputs that once made libhdf5 loop forever run in a child process with a timeout, so a
regression fails the test instead of hanging the suite. The read-only directory is made
immutable with ``chattr +i`` (which holds for root); where chattr is refused, ``os.access``
is patched to deny writing there (in-process only) and the test says so in its id's output.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from ehbench.cli import app

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
ENTRIES = yaml.safe_load((CORPUS / "index.yaml").read_text())
PREFIX = "ehbench: error: "
BOUND_S = 60.0  # generous: a child process imports numba and h5py on a loaded machine (~3 s)


def _ids() -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for e in ENTRIES:
        name = f"{e['args'][0]}-{e['file']}"
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}-{seen[name]}")
    return out


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every path below ``root`` with its size and mtime [ns]."""
    return {
        str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(root.rglob("*"))
    }


def _readonly(path: Path, monkeypatch: pytest.MonkeyPatch) -> bool:
    """Make ``path`` unwritable: chattr +i (True), else a patched os.access (False)."""
    path.mkdir()
    if shutil.which("chattr") and subprocess.run(["chattr", "+i", str(path)]).returncode == 0:
        return True
    real = os.access

    def access(p, mode, *args, **kwargs):  # noqa: ANN001, ANN202
        if Path(p).resolve() == path.resolve() and mode & os.W_OK:
            return False
        return real(p, mode, *args, **kwargs)

    monkeypatch.setattr(os, "access", access)
    return False


def _run(entry: dict, cwd: Path) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of the entry's command, run in ``cwd``."""
    args = [a.replace("{file}", entry["file"]) for a in entry["args"]]
    if entry.get("subprocess"):
        cmd = [sys.executable, "-c", "from ehbench.cli import main; main()", *args]
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=BOUND_S)
        return p.returncode, p.stdout, p.stderr
    result = CliRunner().invoke(app, args)
    return result.exit_code, result.stdout, result.stderr


@pytest.mark.parametrize("entry", ENTRIES, ids=_ids())
def test_bad_input(entry, tmp_path, monkeypatch):
    for name in [entry["file"], entry["file"] + ".sum", *entry.get("with", [])]:
        if (CORPUS / name).is_file():
            shutil.copyfile(CORPUS / name, tmp_path / name)
    immutable = None
    if entry.get("setup") == "directory":
        (tmp_path / "adir").mkdir()
    elif entry.get("setup") == "readonly_dir":
        immutable = tmp_path / "ro"
        if not _readonly(immutable, monkeypatch):
            assert not entry.get("subprocess"), "os.access can only be patched in-process"
            immutable = None
    monkeypatch.chdir(tmp_path)
    before = _snapshot(tmp_path)
    t0 = time.perf_counter()
    try:
        code, out, err = _run(entry, tmp_path)
    finally:
        if immutable is not None:
            subprocess.run(["chattr", "-i", str(immutable)], check=True)
    elapsed = time.perf_counter() - t0
    expected = PREFIX + entry["message"].replace("{file}", entry["file"])
    assert (code, err.splitlines()) == (entry["exit"], [expected]), err
    assert out == ""
    assert _snapshot(tmp_path) == before  # nothing written, nothing touched
    assert elapsed < BOUND_S


def test_a_good_input_through_the_same_harness(tmp_path, monkeypatch):
    """Negative control: the corpus's valid spec and results file pass the same commands
    (exit 0, output on stdout, nothing on stderr), in-process and in a child process."""
    for name in ("good.yaml", "good.h5", "good.h5.sum"):
        shutil.copyfile(CORPUS / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    for entry in (
        {"file": "good.yaml", "args": ["validate", "{file}"]},
        {"file": "good.h5", "args": ["metrics", "{file}", "--json"], "subprocess": True},
        {"file": "good.h5", "args": ["show", "{file}"]},
    ):
        code, out, err = _run(entry, tmp_path)
        assert (code, err) == (0, ""), err
        assert "tiny" in out or "run_id" in out


def test_the_corpus_is_complete_and_small():
    """At least 40 inputs, each file used and under 50 kB, every exit code 2."""
    files = {p.name for p in CORPUS.iterdir() if p.name not in ("index.yaml", "make_corpus.py")}
    used = {e["file"] for e in ENTRIES} | {w for e in ENTRIES for w in e.get("with", [])}
    used |= {f"{name}.sum" for name in used}
    assert len(ENTRIES) >= 40
    assert files - used == set()
    assert all((CORPUS / f).stat().st_size < 50_000 for f in files)
    assert {e["exit"] for e in ENTRIES} == {2}
