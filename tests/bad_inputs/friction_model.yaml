name: tiny
rig: {preset: paper, friction: {model: coulomb}}
controller: {kind: nlc, k_o: 750 1/s}
reference: {kind: pulse, F0: 0 N, F1: 3 kN, t_on: 0.01 s, t_off: 0.03 s, T: 0.005 s}
sim: {Ts: 1 ms, duration: 0.04 s}
