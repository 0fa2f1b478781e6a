"""Provenance of a run: the session record of one invocation (versions, git commit, host,
options, times) and the root attributes of the results file."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.metadata
import json
import os
import platform
import socket
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import joblib

from ehbench import __version__, store
from ehbench.core.clock import now_iso

if TYPE_CHECKING:
    from ehbench.study.options import RunOptions
    from ehbench.study.spec import Spec

PACKAGES = ("numpy", "scipy", "numba", "h5py", "joblib", "pint", "PyYAML", "rich", "typer")
#: session keys copied to the root attributes of the file
ROOT_KEYS = (
    "ehbench_version",
    "git_commit",
    "git_dirty",
    "host",
    "platform",
    "python",
    "started",
    "finished",
)


class GitState:
    """The checkout's commit and whether it is dirty, asked of git in the background: the
    two git processes start when this is made (at the start of a run) and are waited for
    by :meth:`result` (when the session record is written), so their ~10 ms do not hold
    up the run. '' and False without git or a checkout."""

    ARGS = (("rev-parse", "HEAD"), ("status", "--porcelain", "--untracked-files=no"))

    def __init__(self) -> None:
        here = Path(__file__).resolve().parent
        self._procs: list[subprocess.Popen | None] = []
        self._result: tuple[str, bool] | None = None
        for args in self.ARGS:
            try:
                proc = subprocess.Popen(
                    ["git", "-C", str(here), *args], stdout=subprocess.PIPE,
                    stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, text=True,
                )  # fmt: skip
            except OSError:
                proc = None
            self._procs.append(proc)

    def result(self) -> tuple[str, bool]:
        """(commit, dirty): ``git rev-parse HEAD``'s output and whether ``git status`` lists
        a changed tracked file."""
        if self._result is None:
            self._result = self._collect()
        return self._result

    def close(self) -> None:
        """Wait for the git processes (a run that ends without a session record)."""
        self.result()

    def _collect(self) -> tuple[str, bool]:
        outs = []
        for proc in self._procs:
            if proc is None:
                outs.append("")
                continue
            try:
                out, _ = proc.communicate(timeout=10)
            except subprocess.SubprocessError:
                proc.kill()
                proc.communicate()
                out = ""
            outs.append(out.strip() if proc.returncode == 0 else "")
        return outs[0], bool(outs[1])


@functools.cache
def version(name: str) -> str:
    """The installed version of a distribution ('' if it is not installed; looked up once
    per process: the code running is the one imported then)."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return ""


def spec_sha256(spec: Spec) -> str:
    """SHA-256 of the spec's text."""
    return hashlib.sha256(spec.text.encode()).hexdigest()


def session_info(
    spec: Spec, options: RunOptions, n_jobs: int, chunk: int, git_state: GitState | None = None
) -> dict[str, Any]:
    """Provenance of one invocation: versions, git commit (``git_state``'s if given, asked
    in the background since the run started), host, options, start time."""
    import h5py

    commit, dirty = (git_state or GitState()).result()
    packages = {name: version(name) for name in PACKAGES}
    packages["hdf5"] = h5py.version.hdf5_version
    return {
        "started": now_iso(),
        "finished": None,
        "state": "running",
        "ehbench_version": __version__,
        "git_commit": commit,
        "git_dirty": dirty,
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "pid": os.getpid(),
        "python": sys.version.split()[0],
        "cpus": joblib.cpu_count(),
        "packages": packages,
        "argv": sys.argv,
        "spec_name": spec.name,
        "spec_overrides": list(spec.overrides),
        "spec_sha256": spec_sha256(spec),
        "n_jobs": n_jobs,
        "chunk_size": chunk,
        "traces": dataclasses.asdict(options.traces),
        "backend": options.backend,
        "scheduler": options.scheduler,
    }


def root_attrs(spec: Spec, session: dict[str, Any], n_listed: int, n_unique: int) -> dict[str, Any]:
    """The root attributes of the results file for a commit of this session."""
    return {
        "format": store.FORMAT,
        "format_version": store.FORMAT_VERSION,
        "spec_name": spec.name,
        "spec_text": spec.text,
        "spec_overrides": json.dumps(list(spec.overrides)),
        "spec_sha256": spec_sha256(spec),
        "n_listed": n_listed,
        "n_unique": n_unique,
        "packages": json.dumps(session.get("packages", {})),
        **{k: ("" if session.get(k) is None else session[k]) for k in ROOT_KEYS},
    }
