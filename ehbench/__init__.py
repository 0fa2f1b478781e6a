"""ehbench: a simulated electrohydraulic force-control rig for controller robustness studies.

The notebook API (every name is imported on first use, so ``import ehbench`` stays cheap:
it loads none of the compiler, HDF5, plotting or units libraries)::

    from ehbench import load_spec, simulate, trajectory_metrics
    case = load_spec("experiments/nominal.yaml", ["controller.k_o=1000"]).base
    traj = simulate(case)              # a Trajectory: traj["F"], traj["F_d"], traj["i"] (SI)
    trajectory_metrics(traj)           # overshoot_pct, rise_time_s, ... and *_down
    traj, metrics = evaluate(case)     # both at once

    from ehbench import read_table, read_trajectory
    records = read_table("results/robustness.h5")   # run id, study, params, status, metrics

- :func:`load_spec` (:mod:`ehbench.study.spec`): a YAML spec with ``key=value`` overrides;
- :class:`Case`, :class:`SimSettings` (:mod:`ehbench.sim.case`): one closed-loop run;
- :func:`simulate`, :class:`Trajectory` (:mod:`ehbench.sim.simulate`): the compiled loop;
- :func:`evaluate`, :func:`trajectory_metrics` (:mod:`ehbench.sim.evaluate`) and
  :data:`METRIC_KEYS`, :data:`HEADLINE` (:mod:`ehbench.sim.metrics`): the metrics;
- :func:`read_table`, :func:`read_trajectory` (:mod:`ehbench.store`): a results file.
"""

from __future__ import annotations

import importlib
from typing import Any

from ehbench.core.numba_cache import configure as _configure_compiled_cache

_configure_compiled_cache()

__version__ = "0.1.0"

#: Public name -> the module that defines it (imported on first access, PEP 562).
_HOMES: dict[str, str] = {
    "load_spec": "ehbench.study.spec",
    "Case": "ehbench.sim.case",
    "SimSettings": "ehbench.sim.case",
    "simulate": "ehbench.sim.simulate",
    "Trajectory": "ehbench.sim.simulate",
    "evaluate": "ehbench.sim.evaluate",
    "trajectory_metrics": "ehbench.sim.evaluate",
    "METRIC_KEYS": "ehbench.sim.metrics",
    "HEADLINE": "ehbench.sim.metrics",
    "read_table": "ehbench.store",
    "read_trajectory": "ehbench.store",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'ehbench' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value  # the next access is a plain lookup
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
