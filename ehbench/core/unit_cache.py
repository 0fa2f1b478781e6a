"""What :mod:`ehbench.core.units` keeps between processes, so a command's start does not
pay for pint each time: pint's own cache of its parsed unit definitions (a registry loads
in 0.05 s instead of being built in 0.2 s) and a memo of the quantity strings already
converted (string and unit -> the SI float pint gave, written with ``repr``: read back bit
for bit), which lets a spec whose strings were all seen before be read without importing
pint at all (about 0.15 s more).

Both live in ``pint-<stamp>`` of ``$EHBENCH_UNIT_CACHE`` (``off`` or empty: nothing kept,
nothing read), else of ``ehbench`` in the user's cache directory; the stamp changes with
pint's installed files (their modification times and sizes) and with the text of
:mod:`ehbench.core.units` (the conversion the memo stands for), so what one pint, or one
version of that conversion, wrote is never read by another. Only successful conversions
are memoised (an error is raised by pint, in its own words, every time); a file that
cannot be read or written is ignored.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import importlib.util
import json
import os
import tempfile
from pathlib import Path

ENV = "EHBENCH_UNIT_CACHE"  #: the folder of the caches, or "off"
MEMO_FILE = "si.json"
MAX_MEMO = 20_000  #: conversions kept at most (the memo stops growing beyond)

_memo: dict[str, float] | None = None
_dirty = False


def folder() -> Path | None:
    """The cache folder of the installed pint, None when caching is off or pint is absent
    (found once per process and value of the environment variable)."""
    return _folder(os.environ.get(ENV))


@functools.cache
def _folder(env: str | None) -> Path | None:
    if env is not None and env.strip() in ("", "off"):
        return None
    spec = importlib.util.find_spec("pint")
    if spec is None or spec.origin is None:
        return None
    pkg = Path(spec.origin).parent
    try:
        stamp = ";".join(
            f"{st.st_mtime_ns}:{st.st_size}"
            for st in (os.stat(pkg / name) for name in ("__init__.py", "default_en.txt"))
        )
    except OSError:
        return None
    ours = hashlib.sha256(Path(__file__).with_name("units.py").read_bytes()).hexdigest()
    name = "pint-" + hashlib.sha256(f"{pkg}|{stamp}|{ours}".encode()).hexdigest()[:12]
    if env is not None:
        return Path(env) / name
    import platformdirs

    return platformdirs.user_cache_path("ehbench", appauthor=False) / name


def _key(value: str, unit: str) -> str:
    return f"{unit}\n{value}"


def _load() -> dict[str, float]:
    global _memo
    if _memo is None:
        _memo = {}
        where = folder()
        if where is not None:
            try:
                data = json.loads((where / MEMO_FILE).read_text(encoding="utf-8"))
            except (OSError, ValueError):
                data = {}
            if isinstance(data, dict):
                _memo = {k: v for k, v in data.items() if type(v) is float}
    return _memo


def recall(value: str, unit: str) -> float | None:
    """The SI value pint gave for ``value`` in ``unit`` in an earlier process, else None."""
    return _load().get(_key(value, unit))


def remember(value: str, unit: str, x: float) -> None:
    """Keep a successful conversion (written when the process exits)."""
    global _dirty
    memo = _load()
    k = _key(value, unit)
    if k not in memo and len(memo) < MAX_MEMO and folder() is not None:
        memo[k] = float(x)
        if not _dirty:
            atexit.register(save)
        _dirty = True


def save() -> None:
    """Write the memo (merged with what another process wrote meanwhile), atomically."""
    global _dirty
    where = folder()
    if not _dirty or _memo is None or where is None:
        return
    _dirty = False
    try:
        where.mkdir(parents=True, exist_ok=True)
        path = where / MEMO_FILE
        try:
            on_disk = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            on_disk = {}
        merged = (
            {k: v for k, v in on_disk.items() if type(v) is float}
            if isinstance(on_disk, dict)
            else {}
        )
        merged.update(_memo)
        fd, tmp = tempfile.mkstemp(dir=where, prefix=".si-", suffix=".json")
    except OSError:
        return
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(dict(list(merged.items())[:MAX_MEMO]), f)
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
