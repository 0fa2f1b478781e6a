# Grey-box identification of beta_e, Cv_1..4 and C_L from closed-loop position chirps,
# as in the paper's appendix (Eqs 42-49, Table A.1). Run: ehbench identify experiments/identify.yaml
# The procedure and its accuracy: docs/identification.md. Every section is strict: unknown
# keys are errors. Quantities are numbers in SI or strings with units.
name: identify
description: Position chirps on the paper rig, least squares per chamber, Table A.1 values

rig:                    # the truth the experiments run on (same schema as any spec's rig)
  preset: paper         # Table A.1: beta_e 850 MPa, Cv 2.80/2.73/2.77/2.70, C_L 0.5
  # The specimen and friction of the preset before issue 14, on which the chirps, their
  # accuracy and docs/identification.md were worked out: a 1 mm chirp on the issue-14 pad
  # (9.39 MN/m) would need 9.4 kN, near the actuator's rating. Moving the identification
  # onto the new pad (smaller chirps) is left to its own issue.
  specimen: {K_s: 5 MN/m, c_s: 1000 N*s/m, eta: 0}
  friction: {model: tanh, F_s: 30 N, v_s: 10 mm/s}
  sensors:              # realistic transducers (the paper preset has them off)
    p_noise: 20 kPa     # pressure noise, standard deviation
    p_quant: 530 Pa     # 16 bit over 34.5 MPa (5000 psi) transducers
    x_noise: 1 um       # LVDT noise, standard deviation
    x_quant: 1.56 um    # 16 bit over the 102 mm stroke
    f_lvdt: 30 Hz       # the LVDT low-pass the controller sees (stated)

controller:             # position_pi on the 30 Hz-filtered LVDT (ehbench/control/position.py)
  kp: 3 mA/mm
  ki: 10 mA/(mm*s)
  kff: 0.07 A*s/m       # reference velocity fed forward: about (A_b + A_t)/2 / (Cv sqrt(p_S/2))

chirps:                 # linear sweeps f0 -> f1 about `offset`, each one fitted on its own.
                        # Well below the supply-hose resonance (~31 Hz with supply.lines on),
                        # as the paper's experiments: up to 12 Hz the return port stays above
                        # 0 (at 15 Hz the lumped hose already drives it to cavitation). Peak force
                        # K_s (|offset| + amplitude) ~5 kN, well inside A (p_S - p_R) = 9.9 kN
  - {offset: 0 mm, amplitude: 1.0 mm, f0: 1 Hz, f1: 10 Hz, duration: 5 s}
  - {offset: 0.3 mm, amplitude: 0.7 mm, f0: 2 Hz, f1: 12 Hz, duration: 5 s}

experiment:
  settle: 0.5 s         # hold at the offset before the sweep (not fitted)
  tail: 0.3 s           # hold after the sweep (covers the filter edge)
  repeats: 6            # runs per chirp, each with its own noise seed (the spread of
                        # beta_e is ~2.7 % with 3, ~1.1 % with 6: docs/identification.md)
  seed: 0

sim:                    # the closed loop (duration and seed are set per chirp)
  Ts: 1 ms
  substeps: 10

known:                  # what the lab knows besides the records. Geometry (A_b, A_t, V_b, V_t),
                        # supply (p_S, p_R) and the LVDT cut-off (f_lvdt) default to the rig's
                        # own values; set them here to study a wrong belief
  spool_f_n: 120 Hz     # valve datasheet: spool natural frequency (start of the fit)
  spool_zeta: 0.7       # valve datasheet: spool damping (start of the fit)

analysis:
  position_signal: filtered   # the 30 Hz-filtered LVDT the controller records ('raw': unfiltered)
  spool: fitted               # regress on a spool's response to the current: its f_n, zeta
                              # fitted from the datasheet start ('datasheet': as given;
                              # 'none': x_v = i, the paper's assumption)
  supply: measured            # p_S, p_R at the valve ports from two more transducers
                              # ('known': the constants above; biased with supply.lines on)
  bias_correction: true       # pressure-noise covariance subtracted, its variance measured
  noise_from: record          # on the whole records (4th differences; 'hold': the holds only)
  cutoff: 30 Hz               # zero-phase Butterworth on every column and on the target
  order: 4
  trim: 0.2 s
  confidence: 0.95
