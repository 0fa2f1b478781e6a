# ehbench tune experiments/comparison.yaml --controller pid --rule tyreus-luyben
controller:
  kind: pid
  Kp: 3.2714070665310525e-06
  Ki: 0.0001622444152602218
  Kd: 4.759224461345731e-09
  tau_d: 0.001
tuning:
  method: 'Tyreus-Luyben PID (Tyreus and Luyben 1992): Kc = Ku/2.2, tau_I = 2.2 Pu, tau_D = Pu/6.3 from
    the ultimate-gain test'
  rule: tyreus-luyben
  plant:
    k_prime_N_per_As: 55293056.64914051
    theta_step_test_s: 0.00108
    step_test_residual: 0.013823601220906956
    step_test_window_s:
    - 0.097
    - 0.12
    Ku_A_per_N: 7.197095546368316e-06
    Ku_between:
    - 7.193246738893189e-06
    - 7.2009464131804185e-06
    Pu_s: 0.009165204297938904
    theta_effective_s: 0.002291301074484726
    Ku_of_step_model_A_per_N: 2.630422572869674e-05
  Kc_A_per_N: 3.2714070665310525e-06
  tau_I_s: 0.020163449455465592
  tau_D_s: 0.0014547943330061753
  tau_c_s: nan
  tau_c_tried: []
  overshoot_pct: 2.959546422805412
  objective_itae_Ns2: 2.08309077551977
  criteria:
    steady_state_error_frac: 6.867262312942178e-05
    steady_state_error_bound: 0.002
    oscillation_count: 0.0
    oscillation_count_bound: 2
    status: ok
    gain_margin_required: 2.0
    gain_margin_met: 1.383909881963832
    at_gain_margin:
      status: ok
      oscillation_count: 150.0
    delay_margin_required_samples: 1.0
    with_extra_delay:
      status: ok
      oscillation_count: 19.0
    feasible: false
  checks:
    gain_margin_between:
    - 1.3989796725383112
    - 1.4027726912202048
  settings:
    criteria:
      ss_tol: 0.002
      max_oscillations: 2
      gain_margin: 2.0
      delay_margin: 1.0
      margin_bisections: 5
    k_ref: 750.0
    kp_test: 0.1
    test_T: 0.001
    fit_span: 0.02
    theta_max: 0.02
    theta_step: 1.0e-05
    tau_c_factors:
    - 1.0
    - 1.5
    - 2.0
    - 3.0
    - 4.0
    - 6.0
    - 8.0
    ku_top: 8.0
    ku_bisections: 12
    osc_window: 0.2
    osc_tol: 0.002
    simulations: 34
  provenance:
    date: '2026-12-15'
    command: ehbench tune experiments/comparison.yaml --controller pid --rule tyreus-luyben
    spec: comparison
    rig_preset: paper
    rig_digest: 6da9e2be8da820ca
