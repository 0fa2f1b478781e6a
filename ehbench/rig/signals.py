"""Layout of the signal vector ``y`` every compiled controller receives at each sample.

A controller sees only what the rig's sensors provide (and the reference): measured
position, differentiated filtered velocity, chamber pressures, an optional load cell, and the
reference with its analytic derivative.
"""

(Y_X, Y_V, Y_PB, Y_PT, Y_FL, Y_FD, Y_DFD, Y_T, Y_TS) = range(9)
N_SIGNALS = 9
SIGNAL_NAMES = ("x_m", "v_m", "p_b_m", "p_t_m", "F_L_m", "F_d", "dF_d", "t", "Ts")
