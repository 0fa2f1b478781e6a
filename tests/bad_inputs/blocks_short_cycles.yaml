name: blocks_short
rig: {preset: paper}
controller: {kind: nlc}
reference: {kind: sine_blocks, offset: 4 kN, amplitudes: [1 kN, 3 kN], cycles: [6, 1], frequency: 10 Hz}
sim: {Ts: 1 ms, duration: 1 s}
