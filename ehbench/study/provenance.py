"""Provenance of a run: the session record of one invocation (versions, git commit, host,
options, times) and the root attributes of the results file."""

from __future__ import annotations

import dataclasses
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


def git(*args: str) -> str:
    """Output of a git command in ehbench's checkout ('' without git or a checkout)."""
    here = Path(__file__).resolve().parent
    try:
        proc = subprocess.run(
            ["git", "-C", str(here), *args], capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return proc.stdout.strip() if proc.returncode == 0 else ""


def version(name: str) -> str:
    """The installed version of a distribution ('' if it is not installed)."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return ""


def spec_sha256(spec: Spec) -> str:
    """SHA-256 of the spec's text."""
    return hashlib.sha256(spec.text.encode()).hexdigest()


def session_info(spec: Spec, options: RunOptions, n_jobs: int, chunk: int) -> dict[str, Any]:
    """Provenance of one invocation: versions, git commit, host, options, start time."""
    import h5py

    packages = {name: version(name) for name in PACKAGES}
    packages["hdf5"] = h5py.version.hdf5_version
    return {
        "started": now_iso(),
        "finished": None,
        "state": "running",
        "ehbench_version": __version__,
        "git_commit": git("rev-parse", "HEAD"),
        "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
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
