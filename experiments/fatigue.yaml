# Cyclic loading as a fatigue test runs it (docs/metrics.md "Cyclic metrics",
# docs/spec-format.md "Frequency response"): every controller on
#   - a 10 Hz sine of +-3 kN about a 4 kN mean for 2 s (the base case, group `sine`);
#   - block loading: three blocks of 6 cycles at 10 Hz, amplitudes 1, 3 and 2 kN about 4 kN
#     (group `blocks`);
#   - the closed-loop frequency response about the 4 kN mean: stepped sines from 1 to 100 Hz
#     (13 log-spaced points; 100 Hz is 10 samples a cycle of the 1 kHz loop) at a small and
#     a large amplitude, 200 N and 4.9 kN: about 2 % and 50 % of the rated force
#     A_b (p_S - p_R) = 9.85 kN of the paper rig (group `response`);
#   - the small-amplitude response under a mismatch of the controller's beta_e or Cv by
#     factors 0.5 ... 2, 5 to 100 Hz, for the bandwidth sensitivity (group `mismatch`).
# The controllers' models are the nominal (matched) beliefs of experiments/comparison.yaml;
# the PID and LSFI parameters are their tuned defaults (ehbench.control.pid, .lsfi).
#
#   ehbench run experiments/fatigue.yaml -o results/fatigue.h5
#   ehbench analyse results/fatigue.h5          # bandwidths, 45/90 deg lag frequencies
#   ehbench report results/fatigue.h5 -o reports/fatigue/
name: fatigue
description: Sine and block loading at 10 Hz and the closed-loop frequency response of NLC, PID and LSFI
rig:
  preset: paper
controller:
  kind: nlc
  model:
    beta_e: 850 MPa
    Cv: 2.75 cm^3/(s*mA*MPa^0.5)
    C_L: 0.5 cm^3/(s*MPa)
controllers:
  pid:
    model:
      beta_e: 850 MPa
      Cv: 2.75 cm^3/(s*mA*MPa^0.5)
      C_L: 0.5 cm^3/(s*MPa)
  lsfi:
    model:
      beta_e: 850 MPa
      Cv: 2.75 cm^3/(s*mA*MPa^0.5)
      C_L: 0.5 cm^3/(s*MPa)
reference:
  kind: sine
  offset: 4 kN
  amplitude: 3 kN
  frequency: 10 Hz
sim:
  Ts: 1 ms
  duration: 2 s
  substeps: 10
groups:
  sine:
    description: 10 Hz, +-3 kN about 4 kN, 2 s
    vary:
      controller.kind: [nlc, pid, lsfi]
  blocks:
    description: block loading, 6 cycles each of +-1, +-3 and +-2 kN at 10 Hz about 4 kN
    set:
      reference: {kind: sine_blocks, offset: 4 kN, amplitudes: [1 kN, 3 kN, 2 kN],
                  cycles: [6, 6, 6], frequency: 10 Hz}
      sim.duration: 1.9 s
    vary:
      controller.kind: [nlc, pid, lsfi]
  response:
    kind: frequency_response
    description: stepped sines 1-100 Hz about 4 kN, small (200 N) and large (4.9 kN) amplitude
    controllers: [nlc, pid, lsfi]
    frequencies: {from: 1 Hz, to: 100 Hz, n: 13}
    amplitudes: [200 N, 4.9 kN]
    mean: 4 kN
    settle: 0.1 s
    settle_cycles: 1
    cycles: 3
  mismatch:
    kind: frequency_response
    description: small-amplitude response 5-100 Hz with the controller's beta_e or Cv off by x0.5 to x2
    controllers: [nlc, pid, lsfi]
    frequencies: {from: 5 Hz, to: 100 Hz, n: 9}
    amplitudes: [200 N]
    mean: 4 kN
    settle: 0.1 s
    settle_cycles: 1
    cycles: 3
    mismatch:
      controller.model.beta_e: [0.5, 0.71, 1.41, 2.0]
      controller.model.Cv: [0.5, 0.71, 1.41, 2.0]
