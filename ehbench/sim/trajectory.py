"""The sampled result of one run: :class:`Trajectory` and its channel layout.

Kept apart from the compiled loop (:mod:`ehbench.sim.simulate`) so that reading a results
file, which needs only the channel names, never imports numba. The channel indices are
compile-time constants of the numba kernels: the word numba in this docstring puts this file
into the kernel cache's source hash (:mod:`ehbench.core.numba_cache`), so editing the layout
recompiles them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CHANNELS = (
    "t", "F", "F_m", "F_d", "i_cmd", "i", "x_p", "v_p", "p_b", "p_t", "x_v", "p_Sv", "p_Rv",
    "F_L", "x_m", "v_m",
)  # fmt: skip
(C_T, C_F, C_FM, C_FD, C_ICMD, C_I, C_XP, C_VP, C_PB, C_PT, C_XV, C_PSV, C_PRV, C_FL, C_XM,
 C_VM) = range(len(CHANNELS))  # fmt: skip
N_CH = len(CHANNELS)


@dataclass(frozen=True)
class Trajectory:
    """Sampled result of one run: ``data[k, j]`` is channel ``CHANNELS[j]`` at sample k.

    Channels (SI): t [s]; F true pressure force A_b p_b - A_t p_t [N]; F_m the same from the
    measured pressures [N]; F_d reference [N]; i_cmd commanded and i applied current [A];
    x_p [m], v_p [m/s], p_b, p_t [Pa]; x_v spool [A equiv.]; p_Sv, p_Rv valve-port supply and
    return [Pa]; F_L specimen force [N]; x_m filtered LVDT [m]; v_m its derivative [m/s].
    A run stopped early (``status != 'ok'``) has fewer rows than planned.
    """

    data: np.ndarray
    status: str
    n_planned: int
    events: tuple = field(default=())

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, CHANNELS.index(name)]

    @property
    def ok(self) -> bool:
        return self.status == "ok"
