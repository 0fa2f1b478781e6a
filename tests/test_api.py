"""The notebook API of ``ehbench/__init__.py``: every promised name resolves, and
``import ehbench`` stays cheap (workers and ``ehbench --help`` import it)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import ehbench

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numba", "h5py", "matplotlib", "pint", "scipy")


@pytest.mark.parametrize("name", ehbench.__all__)
def test_every_exported_name_resolves(name: str) -> None:
    value = getattr(ehbench, name)
    assert value is not None
    assert name in dir(ehbench)
    exec(f"from ehbench import {name}", {})  # noqa: S102


def test_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no_such_name"):
        ehbench.no_such_name  # noqa: B018


def test_docstring_names_every_export() -> None:
    for name in ehbench.__all__:
        assert name in (ehbench.__doc__ or ""), name


def _modules_after(code: str) -> dict[str, bool]:
    probe = (
        f"import sys, json\n{code}\nprint(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, env=env, cwd=ROOT)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_is_cheap() -> None:
    loaded = _modules_after("import ehbench")
    assert not any(loaded.values()), f"import ehbench loaded {[m for m, v in loaded.items() if v]}"


def test_import_configures_the_cache_without_numba() -> None:
    code = "import os, ehbench\nprint(os.environ['NUMBA_CACHE_DIR'], file=sys.stderr)"
    assert not _modules_after(code)["numba"]


def test_cache_dir_is_keyed_by_the_compiled_sources(tmp_path: Path) -> None:
    from ehbench.core.numba_cache import source_hash

    digest = source_hash(ROOT / "ehbench")
    code = "import os, ehbench\nprint(os.environ['NUMBA_CACHE_DIR'])"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env, cwd=ROOT)  # fmt: skip
    assert out.stdout.strip() == str(tmp_path / digest)
    (tmp_path / "kernel.py").write_text("from numba import njit\n")
    (tmp_path / "cli.py").write_text("import typer\n")
    before = source_hash(tmp_path)
    (tmp_path / "cli.py").write_text("import typer  # edited\n")
    assert source_hash(tmp_path) == before  # an edit outside the compiled code: same cache
    (tmp_path / "kernel.py").write_text("from numba import njit  # edited\n")
    assert source_hash(tmp_path) != before


def test_numba_imported_first_gets_the_cache_dir(tmp_path: Path) -> None:
    code = ("import numba, ehbench, os\n"
            "assert numba.config.CACHE_DIR == os.environ['NUMBA_CACHE_DIR']")  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=ROOT)
