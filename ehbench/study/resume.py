"""Resuming a study: what the output already holds. Refuses an output of another spec
(unless --force), commits the journal of an interrupted run as its own session (every
stored run kept: those the spec no longer lists stay as stale runs), and tells which stored
runs count as done and whether the file's listing must be rewritten."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ehbench import store
from ehbench.sim.metrics import ALL_METRIC_KEYS
from ehbench.store import Journal, ResultsError
from ehbench.study.provenance import root_attrs

if TYPE_CHECKING:
    from ehbench.study.spec import Spec


def check_output(out: Path, spec: Spec, force: bool) -> dict[str, Any] | None:
    """The existing output's contents; refuse one from another spec unless --force
    (which replaces it whatever it holds: not even read)."""
    if force:
        return None
    try:
        info = store.inspect_output(out)
    except ResultsError as exc:
        raise ResultsError(f"{exc}; use --force to replace it") from None
    if info is not None and info["spec_name"] != spec.name:
        raise ResultsError(
            f"{out}: made from spec {info['spec_name']!r}, not {spec.name!r}; "
            f"use --force to overwrite it or -o another file"
        )
    return info


def current(info: dict[str, Any] | None) -> bool:
    """Whether the output's runs have this version's metric keys (else none is kept)."""
    return info is not None and info["metric_keys"] == tuple(ALL_METRIC_KEYS)


def recover(
    out: Path, spec: Spec, force: bool, info: dict[str, Any] | None, listings: list[store.Listing]
) -> tuple[dict[str, Any] | None, int]:
    """Commit the journal of an interrupted run (as its own session); returns the output's
    contents afterwards and the number of runs recovered."""
    journal = Journal.recover(out)
    if journal is None:
        return info, 0
    if journal.header.get("spec_name") != spec.name and not force:
        journal.close()
        raise ResultsError(
            f"{journal.path}: left by a run of spec "
            f"{journal.header.get('spec_name')!r}; use --force"
        )
    n = len(journal.index)
    if force or not n or _committed(journal.header, info):
        journal.remove()
        return info, 0
    header = {**journal.header, "state": "interrupted"}
    sessions = (info["sessions"] if info else []) + [header]
    keep = frozenset(info["runs"]) if info is not None and current(info) else frozenset()
    root = root_attrs(spec, header, len(listings), len({x.run_id for x in listings}))
    try:
        store.commit(out, listings, journal, keep, root, sessions)
    finally:
        journal.close()
    journal.remove()
    return store.inspect_output(out), n


def _committed(header: dict[str, Any], info: dict[str, Any] | None) -> bool:
    """Whether the journal's session ended in a final commit already: the file's last
    session is the journal's (same start, host and pid) and is done or interrupted, not
    running (a periodic commit), so that every record of the journal is in the file. A kill
    after that commit and before the journal's removal leaves such a journal; committing it
    again would add a false interrupted session and write every run twice."""
    sessions = info["sessions"] if info else []
    if not sessions:
        return False
    last = sessions[-1]
    same = all(last.get(k) == header.get(k) for k in ("started", "host", "pid"))
    return same and last.get("state") in ("done", "interrupted")


def reusable(info: dict[str, Any] | None) -> dict[str, str]:
    """Runs of the output that count as done: same metric keys, status not error."""
    if info is None or not current(info):
        return {}
    return {rid: st for rid, st in info["runs"].items() if st != store.ERROR}


def index_changed(
    info: dict[str, Any] | None, listings: list[store.Listing], stale: set[str]
) -> bool:
    """Whether the next file's listing differs from the stored one: renamed or reordered
    groups, a different set of stale runs, runs to drop (``--prune``)."""
    if info is None:
        return True
    stored = set(info["runs"])
    now = [(x.study, x.label, x.run_id) for x in listings if x.run_id in stored]
    dropped = stored - {x.run_id for x in listings} - stale
    return now != [tuple(r) for r in info["index"]] or set(info["stale"]) != stale or bool(dropped)
