"""One case end to end: simulate, then measure. The unit of work a scheduler runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ehbench.sim.case import Case
from ehbench.sim.metrics import run_metrics
from ehbench.sim.simulate import CHANNELS, Trajectory, simulate
from ehbench.sim.verdict import planned_end


def trajectory_metrics(traj: Trajectory) -> dict[str, float]:
    """Step metrics of a trajectory on the true pressure force F (docs/metrics.md)."""
    t_end = planned_end(traj)  # a run stopped early must not look complete to its last window
    return run_metrics(traj["t"], traj["F"], traj["F_d"], traj["i"], traj["x_p"], traj.events,
                       t_end=t_end)  # fmt: skip


def evaluate(case: Case) -> tuple[Trajectory, dict[str, float]]:
    """Simulate a case and compute its metrics."""
    traj = simulate(case)
    return traj, trajectory_metrics(traj)


def write_trajectory(traj: Trajectory, path: Path) -> None:
    """Save every channel: .npz (arrays by channel name) or .csv (header row)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".npz":
        np.savez_compressed(path, status=traj.status, **{c: traj[c] for c in CHANNELS})
    else:
        np.savetxt(path, traj.data, delimiter=",", header=",".join(CHANNELS), comments="")
