name: fr_nyquist
rig: {preset: paper}
controller: {kind: pid}
reference: {kind: sine, offset: 4 kN, amplitude: 200 N, frequency: 10 Hz}
sim: {Ts: 1 ms, duration: 0.5 s}
groups:
  response:
    kind: frequency_response
    frequencies: [10 Hz, 100 Hz, 600 Hz]
    amplitudes: [200 N]
