"""Scheduling a run on the cores: how many workers (``-j``), how many cases per task, and the
sizes of the tasks, from a rough estimate of each case's kernel time."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeVar

import joblib

from ehbench.sim.case import Case

#: Rough kernel cost for the auto choices [s per RK4 substep; s per reference-integrator
#: sample], measured on the two-core development machine.
COST_RK4_SUBSTEP = 0.35e-6
COST_REFERENCE_SAMPLE = 1.0e-3
#: What a pool of workers costs before its first case [s]: numpy, scipy, numba and ehbench
#: imported and numba's registries loaded, once, by the workers' fork server (or by each
#: worker with EHBENCH_WORKER_START=loky), then the kernels loaded from numba's cache; while
#: the parent expands the cases (:func:`ehbench.study.loky_stream.prestart`). Measured as
#: the extra wall time of a cold ``ehbench run -j 2`` over ``-j 1`` on 10 one-second cases:
#: 0.4-0.5 s (three pairs, load 0.4) and -0.06-0.3 s (three more, load 1.0) with the fork
#: server; it was about 1 s with loky's own start.
WORKER_START_S = 0.5
TASK_S = 0.5  #: a task (chunk of cases) aims at no more than this kernel time [s]
TASKS_PER_WORKER = 4  #: at least this many tasks per worker, for balance at the end

T = TypeVar("T")


def estimate_s(case: Case) -> float:
    """Rough kernel time of a case [s] (for the auto choices only)."""
    samples = case.sim.duration / case.sim.Ts + 1
    if case.sim.integrator == "reference":
        return samples * COST_REFERENCE_SAMPLE
    return samples * case.sim.substeps * COST_RK4_SUBSTEP


def pays(kernel_s: float, cores: int) -> bool:
    """Whether a pool of ``cores`` workers finishes ``kernel_s`` of estimated kernel time
    sooner than this process alone: WORKER_START_S + kernel_s / cores < kernel_s, i.e. the
    kernel time saved exceeds the workers' start-up."""
    return cores > 1 and kernel_s * (1 - 1 / cores) > WORKER_START_S


def jobs_for(requested: int, n_cases: int, kernel_s: float) -> int:
    """Workers to use for ``n_cases`` of ``kernel_s`` estimated kernel time in all: N; -1 all
    cores (-2 all but one, ...); 0 auto (all cores when they pay for their start-up,
    :func:`pays`; else this process)."""
    cores = joblib.cpu_count()
    if requested > 0:
        n = requested
    elif requested < 0:
        n = max(1, cores + 1 + requested)
    else:
        n = cores if pays(kernel_s, cores) else 1
    return max(1, min(n, n_cases))


def resolve_jobs(requested: int, cases: Sequence[Case]) -> int:
    """:func:`jobs_for` the cases (their estimated kernel times summed)."""
    return jobs_for(requested, len(cases), sum(map(estimate_s, cases)))


def resolve_chunk(requested: int, cases: Sequence[Case], n_jobs: int) -> int:
    """Largest cases per task: ``--chunk`` if given, else about TASK_S of kernel time, and
    for a pool at most 1/TASKS_PER_WORKER of a worker's share."""
    if requested > 0 or not cases:
        return max(1, requested)
    return chunk_for(requested, len(cases), sum(map(estimate_s, cases)) / len(cases), n_jobs)


def chunk_for(requested: int, n_cases: int, per_case_s: float, n_jobs: int) -> int:
    """:func:`resolve_chunk` of ``n_cases`` whose estimated kernel time is ``per_case_s``
    on average (a run that dispatches before its expansion ends: the count known, the
    times estimated from the cases expanded so far)."""
    if requested > 0 or n_cases < 1:
        return max(1, requested)
    by_time = max(1, int(TASK_S / max(per_case_s, 1e-6)))
    if n_jobs == 1:
        return by_time  # in process: chunks only set how often progress and commits happen
    return max(1, min(by_time, math.ceil(n_cases / (TASKS_PER_WORKER * n_jobs))))


def guided_size(left: int, largest: int, n_jobs: int, fixed: bool) -> int:
    """The size of the next task with ``left`` cases to go (:func:`chunk_sizes`)."""
    if fixed or n_jobs == 1:
        return min(largest, left)
    return min(largest, max(1, math.ceil(left / (2 * n_jobs))), left)


def chunk_sizes(n: int, largest: int, n_jobs: int, fixed: bool) -> list[int]:
    """Sizes of the tasks for n cases. A pool gets guided sizes, each about the remaining
    work over 2 n_jobs (at most ``largest``), so that the last tasks are small and no worker
    waits long for another at the end; one job, or ``--chunk``, gets equal sizes."""
    sizes, left = [], n
    while left:
        size = guided_size(left, largest, n_jobs, fixed)
        sizes.append(size)
        left -= size
    return sizes


def split(items: Sequence[T], sizes: Sequence[int]) -> list[list[T]]:
    """The items cut into consecutive chunks of the given sizes."""
    chunks, start = [], 0
    for size in sizes:
        chunks.append(list(items[start : start + size]))
        start += size
    return chunks
