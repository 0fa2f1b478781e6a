name: sine_few
rig: {preset: paper}
controller: {kind: nlc}
reference: {kind: sine, offset: 4 kN, amplitude: 3 kN, frequency: 250 Hz}
sim: {Ts: 1 ms, duration: 0.5 s}
