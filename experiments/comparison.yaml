# Fig 4 of the paper: the nominal NLC against a well-tuned PID and an LSFI controller, on
# the nominal reference (a smooth 3 kN pulse of the Eq (39) shape, T = 0.02 s, applied at
# 0.1 s and removed at 0.6 s) and the paper rig.
#
# The base case is the NLC (k_o takes its default, 750 1/s). The controller section holds
# only `kind` and `model`, which every controller kind shares, so the same file runs each of
# them:
#
#   ehbench simulate experiments/comparison.yaml --json                          # NLC
#   ehbench simulate experiments/comparison.yaml --json --set controller.kind=pid
#   ehbench simulate experiments/comparison.yaml --json --set controller.kind=lsfi
#
# The PID and LSFI defaults (ehbench.control.pid.PIDParams, ehbench.control.lsfi.LSFIParams)
# are the results of `ehbench tune` on this file; tests/test_tune.py re-tunes and checks them.
# "Well tuned" (ehbench.tune, docs/controllers.md "Tuning"), for both controllers and both
# steps (application and removal), all by simulation on the rig:
#   |steady-state error| <= 0.2 % of the step; oscillation_count <= 2 (no sustained
#   oscillation); gain margin >= 2 (every feedback gain x 2: still stable, oscillation_count
#   <= 2); delay margin >= 1 sample (sim.delay 1 at the nominal gains: the same).
#
# PID: the default is the SIMC PI (Skogestad 2003) from the plant measured on this rig,
#   `ehbench tune experiments/comparison.yaml --controller pid --rule simc`; its full record
#   (identified k', theta, Ku, Pu, tau_c, every criterion, provenance) is
#   experiments/tuning/pid_simc.yaml, with the Tyreus-Luyben and min-ITAE records beside it.
#   `make tune` re-runs all three and rewrites the records, the PIDParams defaults and the
#   pid_rules groups of experiments/robustness.yaml (docs/controllers.md, "Tuning rules").
#   SIMC on the paper preset (2026-12-15, issue-14 physics, rig digest 3383d4f29adc91ed in
#   the record): k' = 8.36e7 N/(A s) (step test), Ku = 8.96e-6 A/N, Pu = 10.89 ms
#   (ultimate-gain test), theta = Pu/4 = 2.72 ms, tau_c = theta (the first tried; it meets
#   every criterion on this rig):
#   controller: {kind: pid, Kp: 2.1957375263763054e-06, Ki: 0.00010077412198374572, Kd: 0.0}
#   Kc = 2.196e-6 A/N, tau_I = 21.8 ms; gains x 2: ok, 0 sign changes; one extra sample of
#   delay: ok, 0; feasible.
#
# LSFI record (ehbench tune experiments/comparison.yaml --controller lsfi --out
#   results/tune/comparison_lsfi.yaml; 2026-12-15; same rig; the design model's K_s is the
#   preset pad's 9.39 MN/m, ehbench.control.model.PlantModel):
#   controller: {kind: lsfi, design: poles, wn: [142.03011940212164, 1389.8556026039844],
#                zeta: [0.7, 0.051049642322431074]}
#   pole family: dominant (force/integral) pair (omega, 0.7); hydraulic pair left at its
#     open-loop eigenvalues on the model at the step's mean force 1.5 kN (1389.86 rad/s,
#     damping 0.0510); sum-pressure mode kept
#   omega = 142.03 rad/s, the fastest meeting the criteria: grid 20 rad/s x 2^(k/4) up to the
#     hydraulic frequency, 6 log bisections (0.27 % resolution); feasible from 20.0 to
#     142.0 rad/s (above it the gain margin fails first: 1.96 at 142.4 rad/s), 136 simulations
#   criteria: steady-state error 4.8e-5, oscillation_count 0; gains x 2: ok, oscillation_count
#     0; one extra sample of delay: ok, 0; measured gain margin in [2.005, 2.011); ITAE 4.16
#   To give the poles explicitly:
#     --set controller.kind=lsfi --set "controller.wn=[142.03011940212164, 1389.8556026039844]"
#     --set "controller.zeta=[0.7, 0.051049642322431074]"
name: comparison
description: NLC vs well-tuned PID vs LSFI on the nominal pulse reference (Fig 4)
rig:
  preset: paper
controller:
  kind: nlc
  model:
    beta_e: 850 MPa
    Cv: 2.75 cm^3/(s*mA*MPa^0.5)
    C_L: 0.5 cm^3/(s*MPa)
reference:
  kind: pulse
  F0: 0 N
  F1: 3 kN
  t_on: 0.1 s
  t_off: 0.6 s
  T: 0.02 s
sim:
  Ts: 1 ms
  duration: 1.0 s
  substeps: 10
