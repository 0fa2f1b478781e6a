"""ehbench: a simulated electrohydraulic force-control rig for controller robustness studies.

The notebook API::

    from ehbench import simulate, load_spec
    case = load_spec("experiments/nominal.yaml").base
    traj = simulate(case)
"""

from ehbench.core.numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

__version__ = "0.1.0"
