# The paper's experiments (Figs 4-8) on the simulated rig, one group per figure.
# Base case: the nominal NLC (k_o = 750 1/s, Table A.1 model values) on a smooth 3 kN step
# of the Eq (39) shape (T = 0.02 s), applied at 0.1 s and removed at 0.6 s.
# Each group changes one thing and keeps the rest nominal, as the paper does; the nominal
# case appears in several groups and is run once (docs/spec-format.md).
# The groups ending in _alt repeat the claim groups on a second reference (5 kN step,
# T = 0.03 s), so the report can say whether the conclusions sit on a knife edge
# (issue 8); integrator_check reruns the nominal case with the scipy reference integrator,
# which gives claim C13 its measured integration tolerance; pid_ki (and pid_ki_alt) is the
# tuned PID of comparison with its integral gain x 0.25, all else equal, for claim C14
# (a zip over controller.kind cannot hold it: the NLC and LSFI have no Ki).
name: robustness
description: NLC against PID and LSFI, k_o tuning, and robustness to the controller's beta_e, Cv and CL
rig:
  preset: paper
controller:
  kind: nlc
  k_o: 750 1/s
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

# Fields of the other controllers, used when a group switches controller.kind.
# Empty blocks take each controller's documented defaults (its tuned gains and the
# Table A.1 model); give fields here to override them.
controllers:
  pid: {}
  lsfi: {}

groups:
  comparison:            # Fig 4: NLC against a well-tuned PID and LSFI
    description: NLC, PID and LSFI on the same reference
    mode: zip
    vary:
      controller.kind: [nlc, pid, lsfi]
  ko:                    # Fig 5: tuning the nominal NLC with k_o
    description: NLC error-dynamics gain k_o
    vary:
      controller.k_o: [250, 500, 750, 1000, 1500, 2000]
  beta_e:                # Fig 6: the controller's bulk modulus (x 0.84 for claim C11)
    description: controller beta_e as a fraction of nominal
    vary:
      controller.model.beta_e: {scale: [0.5, 0.75, 0.84, 1.0, 1.25, 1.5]}
  cv:                    # Fig 7: the controller's valve coefficient
    description: controller Cv as a fraction of nominal
    vary:
      controller.model.Cv: {scale: [0.75, 0.84, 1.0, 1.16, 1.25]}
  cl:                    # Fig 8: the controller's leakage coefficient, up to 200 % and negative
    description: controller C_L, nominal 0.5 cm^3/(s MPa)
    vary:
      controller.model.C_L: ["-0.5 cm^3/(s*MPa)", 0, "0.5 cm^3/(s*MPa)", "1.0 cm^3/(s*MPa)",
                             "1.5 cm^3/(s*MPa)"]
  ports:                 # claim C13: the step asymmetry from averaged per-port Cv
    description: rig valve ports as identified (Table A.1) against all equal to their mean
    mode: zip
    vary:
      rig.valve.Cv1: [2.80 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv2: [2.73 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv3: [2.77 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv4: [2.70 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
  integrator_check:      # C13: the integration tolerance, measured (rk4 against scipy Radau)
    description: the nominal case with the reference integrator
    vary:
      sim.integrator: [rk4, reference]
  pid_ki:                # claim C14 (Fig 4, text): the tuned PID of comparison, Ki x 0.25
    description: the tuned PID with its integral gain x 0.25, all else equal
    set: {controller.kind: pid}
    vary:
      controller.Ki: {scale: [0.25]}

  # --- the same claims on a second reference: 5 kN, T = 0.03 s --------------------------
  comparison_alt:
    mode: zip
    set: &alt {reference.F1: 5 kN, reference.T: 0.03 s, reference.t_on: 0.15 s,
               reference.t_off: 0.65 s}
    vary:
      controller.kind: [nlc, pid, lsfi]
  ko_alt:
    set: *alt
    vary:
      controller.k_o: [250, 500, 750, 1000, 1500, 2000]
  beta_e_alt:
    set: *alt
    vary:
      controller.model.beta_e: {scale: [0.5, 0.75, 0.84, 1.0, 1.25, 1.5]}
  cv_alt:
    set: *alt
    vary:
      controller.model.Cv: {scale: [0.75, 0.84, 1.0, 1.16, 1.25]}
  cl_alt:
    set: *alt
    vary:
      controller.model.C_L: ["-0.5 cm^3/(s*MPa)", 0, "0.5 cm^3/(s*MPa)", "1.0 cm^3/(s*MPa)",
                             "1.5 cm^3/(s*MPa)"]
  ports_alt:
    set: *alt
    mode: zip
    vary:
      rig.valve.Cv1: [2.80 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv2: [2.73 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv3: [2.77 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv4: [2.70 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
  integrator_check_alt:
    set: *alt
    vary:
      sim.integrator: [rk4, reference]
  pid_ki_alt:
    set: {<<: *alt, controller.kind: pid}
    vary:
      controller.Ki: {scale: [0.25]}

  # --- the claim groups again on realistic sensors (issue 21) ---------------------------
  # The transducers of experiments/identify.yaml (pressure noise 20 kPa, quantisation
  # 530 Pa, LVDT noise 1 um), every case repeated over 8 noise seeds (groups.<name>.noise,
  # docs/spec-format.md). The claims are judged on the ensemble-mean force of the 8 seeds and
  # on each seed alone ("k of 8", docs/claims.md). No integrator_check: the integration
  # tolerance is a property of the integrator, measured on the noise-free groups.
  comparison_noisy:
    mode: zip
    set: &noisy {rig.sensors.p_noise: 20 kPa, rig.sensors.x_noise: 1 um,
                 rig.sensors.p_quant: 530 Pa}
    noise: &seeds {seeds: 8}
    vary:
      controller.kind: [nlc, pid, lsfi]
  ko_noisy:
    set: *noisy
    noise: *seeds
    vary:
      controller.k_o: [250, 500, 750, 1000, 1500, 2000]
  beta_e_noisy:
    set: *noisy
    noise: *seeds
    vary:
      controller.model.beta_e: {scale: [0.5, 0.75, 0.84, 1.0, 1.25, 1.5]}
  cv_noisy:
    set: *noisy
    noise: *seeds
    vary:
      controller.model.Cv: {scale: [0.75, 0.84, 1.0, 1.16, 1.25]}
  cl_noisy:
    set: *noisy
    noise: *seeds
    vary:
      controller.model.C_L: ["-0.5 cm^3/(s*MPa)", 0, "0.5 cm^3/(s*MPa)", "1.0 cm^3/(s*MPa)",
                             "1.5 cm^3/(s*MPa)"]
  ports_noisy:
    set: *noisy
    noise: *seeds
    mode: zip
    vary:
      rig.valve.Cv1: [2.80 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv2: [2.73 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv3: [2.77 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv4: [2.70 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
  pid_ki_noisy:
    set: {<<: *noisy, controller.kind: pid}
    noise: *seeds
    vary:
      controller.Ki: {scale: [0.25]}

  comparison_alt_noisy:
    mode: zip
    set: &alt_noisy {<<: [*alt, *noisy]}
    noise: *seeds
    vary:
      controller.kind: [nlc, pid, lsfi]
  ko_alt_noisy:
    set: *alt_noisy
    noise: *seeds
    vary:
      controller.k_o: [250, 500, 750, 1000, 1500, 2000]
  beta_e_alt_noisy:
    set: *alt_noisy
    noise: *seeds
    vary:
      controller.model.beta_e: {scale: [0.5, 0.75, 0.84, 1.0, 1.25, 1.5]}
  cv_alt_noisy:
    set: *alt_noisy
    noise: *seeds
    vary:
      controller.model.Cv: {scale: [0.75, 0.84, 1.0, 1.16, 1.25]}
  cl_alt_noisy:
    set: *alt_noisy
    noise: *seeds
    vary:
      controller.model.C_L: ["-0.5 cm^3/(s*MPa)", 0, "0.5 cm^3/(s*MPa)", "1.0 cm^3/(s*MPa)",
                             "1.5 cm^3/(s*MPa)"]
  ports_alt_noisy:
    set: *alt_noisy
    noise: *seeds
    mode: zip
    vary:
      rig.valve.Cv1: [2.80 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv2: [2.73 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv3: [2.77 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
      rig.valve.Cv4: [2.70 cm^3/(s*mA*MPa^0.5), 2.75 cm^3/(s*mA*MPa^0.5)]
  pid_ki_alt_noisy:
    set: {<<: [*alt, *noisy], controller.kind: pid}
    noise: *seeds
    vary:
      controller.Ki: {scale: [0.25]}
  # --- pid_rules: generated by experiments/make_tuning.py (make tune); do not edit ---
  pid_rules.simc:
    description: PID by the simc rule; nominal, gains x 2, one extra sample of delay, Ki x 0.25
    mode: zip
    set: {controller.kind: pid}
    vary:
      controller.Kp: [2.1957375263763054e-06, 4.391475052752611e-06, 2.1957375263763054e-06, 2.1957375263763054e-06]
      controller.Ki: [0.00010077412198374572, 0.00020154824396749143, 0.00010077412198374572, 2.519353049593643e-05]
      controller.Kd: [0.0, 0.0, 0.0, 0.0]
      sim.delay: [0, 0, 1, 0]
  pid_rules.tyreus-luyben:
    description: PID by the tyreus-luyben rule; nominal, gains x 2, one extra sample of delay, Ki x 0.25
    mode: zip
    set: {controller.kind: pid}
    vary:
      controller.Kp: [4.0736723345306495e-06, 8.147344669061299e-06, 4.0736723345306495e-06, 4.0736723345306495e-06]
      controller.Ki: [0.00016996598174683273, 0.00033993196349366546, 0.00016996598174683273, 4.249149543670818e-05]
      controller.Kd: [7.044447711071566e-09, 1.4088895422143131e-08, 7.044447711071566e-09, 7.044447711071566e-09]
      sim.delay: [0, 0, 1, 0]
  pid_rules.min-itae:
    description: PID by the min-itae rule; nominal, gains x 2, one extra sample of delay, Ki x 0.25
    mode: zip
    set: {controller.kind: pid}
    vary:
      controller.Kp: [2.359051351035701e-06, 4.718102702071402e-06, 2.359051351035701e-06, 2.359051351035701e-06]
      controller.Ki: [0.001273372521440462, 0.002546745042880924, 0.001273372521440462, 0.0003183431303601155]
      controller.Kd: [1.1024941760205741e-08, 2.2049883520411482e-08, 1.1024941760205741e-08, 1.1024941760205741e-08]
      sim.delay: [0, 0, 1, 0]
  pid_rules_alt.simc:
    description: PID by the simc rule; nominal, gains x 2, one extra sample of delay, Ki x 0.25
    mode: zip
    set: {<<: *alt, controller.kind: pid}
    vary:
      controller.Kp: [2.1957375263763054e-06, 4.391475052752611e-06, 2.1957375263763054e-06, 2.1957375263763054e-06]
      controller.Ki: [0.00010077412198374572, 0.00020154824396749143, 0.00010077412198374572, 2.519353049593643e-05]
      controller.Kd: [0.0, 0.0, 0.0, 0.0]
      sim.delay: [0, 0, 1, 0]
  pid_rules_alt.tyreus-luyben:
    description: PID by the tyreus-luyben rule; nominal, gains x 2, one extra sample of delay, Ki x 0.25
    mode: zip
    set: {<<: *alt, controller.kind: pid}
    vary:
      controller.Kp: [4.0736723345306495e-06, 8.147344669061299e-06, 4.0736723345306495e-06, 4.0736723345306495e-06]
      controller.Ki: [0.00016996598174683273, 0.00033993196349366546, 0.00016996598174683273, 4.249149543670818e-05]
      controller.Kd: [7.044447711071566e-09, 1.4088895422143131e-08, 7.044447711071566e-09, 7.044447711071566e-09]
      sim.delay: [0, 0, 1, 0]
  pid_rules_alt.min-itae:
    description: PID by the min-itae rule; nominal, gains x 2, one extra sample of delay, Ki x 0.25
    mode: zip
    set: {<<: *alt, controller.kind: pid}
    vary:
      controller.Kp: [2.359051351035701e-06, 4.718102702071402e-06, 2.359051351035701e-06, 2.359051351035701e-06]
      controller.Ki: [0.001273372521440462, 0.002546745042880924, 0.001273372521440462, 0.0003183431303601155]
      controller.Kd: [1.1024941760205741e-08, 2.2049883520411482e-08, 1.1024941760205741e-08, 1.1024941760205741e-08]
      sim.delay: [0, 0, 1, 0]
  # --- end pid_rules ---
