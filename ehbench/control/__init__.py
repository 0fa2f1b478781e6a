"""Controllers: an explicit registry from the spec's ``kind`` to its parameters and kernel.

Each entry names the frozen parameter dataclass, the integer id used by the compiled
dispatch (:mod:`ehbench.control.dispatch`), a ``pack(params, ctx)`` function that turns the
parameters into the float vector the kernel reads, and ``initial_state(params, ctx)``.
``ctx`` is a :class:`DesignContext`: what a controller may use at design time besides its own
parameters (the reference and the sample time), never the rig's truth.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ehbench.control import dispatch, lsfi, nlc, nlc_lf, nlc_pl, pid, smc
from ehbench.control import position as position_pi


@dataclass(frozen=True)
class DesignContext:
    """Design-time information: the reference trajectory and the sample time Ts [s]."""

    reference: Any
    Ts: float


@dataclass(frozen=True)
class ControllerEntry:
    kind_id: int
    params_cls: type
    pack: Callable[[Any, DesignContext], np.ndarray]
    initial_state: Callable[[Any, DesignContext], np.ndarray]


CONTROLLERS: dict[str, ControllerEntry] = {
    "nlc": ControllerEntry(dispatch.ID_NLC, nlc.NLCParams, nlc.pack, nlc.initial_state),
    "pid": ControllerEntry(dispatch.ID_PID, pid.PIDParams, pid.pack, pid.initial_state),
    "lsfi": ControllerEntry(dispatch.ID_LSFI, lsfi.LSFIParams, lsfi.pack, lsfi.initial_state),
    "smc": ControllerEntry(dispatch.ID_SMC, smc.SMCParams, smc.pack, smc.initial_state),
    "nlc_pl": ControllerEntry(
        dispatch.ID_NLC_PL, nlc_pl.NLCPLParams, nlc_pl.pack, nlc_pl.initial_state
    ),
    "nlc_lf": ControllerEntry(
        dispatch.ID_NLC_LF, nlc_lf.NLCLFParams, nlc_lf.pack, nlc_lf.initial_state
    ),
    "position_pi": ControllerEntry(
        dispatch.ID_POSITION_PI,
        position_pi.PositionPIParams,
        position_pi.pack,
        position_pi.initial_state,
    ),
}
