"""The repository stands alone: no tracked file points into a folder beside it (a user who
clones ehbench has only the repository), and the documents the code and docs cite exist."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_FOLDER = "sha" + "red"  # spelt in two parts so that this file does not match itself
OUTSIDE = re.compile(rf"\.\./{_FOLDER}|{_FOLDER}/(CLAIMS|RIG-NOTES|DESIGN)\.md|{_FOLDER}/paper")


def _tracked() -> list[Path]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:  # not a git checkout (an sdist): every text file below the root
        return [p for p in ROOT.rglob("*") if p.is_file() and ".venv" not in p.parts]
    return [ROOT / line for line in out.stdout.splitlines()]


def test_no_tracked_file_points_outside_the_repository():
    hits = []
    for path in _tracked():
        if not path.is_file() or path.suffix in {".h5", ".png"}:
            continue
        text = path.read_text(errors="ignore")
        hits += [f"{path.relative_to(ROOT)}:{n}" for n, line in enumerate(text.splitlines(), 1)
                 if OUTSIDE.search(line)]  # fmt: skip
    assert not hits, "tracked files point outside the repository: " + ", ".join(hits)


def test_the_checker_finds_a_pointer():
    assert OUTSIDE.search(f"see `../{_FOLDER}/RIG-NOTES.md`")
    assert not OUTSIDE.search("see docs/rig-notes.md")


def test_the_cited_documents_exist():
    for name in ("docs/claims.md", "docs/rig-notes.md", "docs/architecture.md", "CITATION.cff"):
        assert (ROOT / name).is_file(), name
    assert "## Reference" in (ROOT / "README.md").read_text()
