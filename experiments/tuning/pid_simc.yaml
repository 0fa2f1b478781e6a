# ehbench tune experiments/comparison.yaml --controller pid --rule simc
controller:
  kind: pid
  Kp: 2.1957375263763054e-06
  Ki: 0.00010077412198374572
  Kd: 0.0
  tau_d: 0.001
tuning:
  method: 'SIMC PI for an integrating process with delay (Skogestad 2003, J. Process Control 13:291-309):
    Kc = 1/(k'' (tau_c + theta)), tau_I = 4 (tau_c + theta); theta = Pu/4 from the ultimate-gain test,
    k'' from the step test; tau_c the first of tau_c_factors x theta meeting the criteria'
  rule: simc
  plant:
    k_prime_N_per_As: 83608063.72285898
    theta_step_test_s: 0.0013000000000000002
    step_test_residual: 0.01504566086320846
    step_test_window_s:
    - 0.097
    - 0.12
    Ku_A_per_N: 8.962079135967429e-06
    Ku_between:
    - 8.95728646412516e-06
    - 8.96687437216928e-06
    Pu_s: 0.01089435205761686
    theta_effective_s: 0.002723588014404215
    Ku_of_step_model_A_per_N: 1.4452013513559537e-05
  Kc_A_per_N: 2.1957375263763054e-06
  tau_I_s: 0.02178870411523372
  tau_D_s: 0.0
  tau_c_s: 0.002723588014404215
  tau_c_tried:
  - tau_c_over_theta: 1.0
    feasible: true
  overshoot_pct: 2.329195435052634
  objective_itae_Ns2: 2.007977294872182
  criteria:
    steady_state_error_frac: 6.430729422480151e-05
    steady_state_error_bound: 0.002
    oscillation_count: 0.0
    oscillation_count_bound: 2
    status: ok
    gain_margin_required: 2.0
    gain_margin_met: 2.0
    at_gain_margin:
      status: ok
      oscillation_count: 0.0
    delay_margin_required_samples: 1.0
    with_extra_delay:
      status: ok
      oscillation_count: 0.0
    feasible: true
  checks:
    gain_margin_between:
    - 3.0927843662820433
    - 3.10116975537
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
    simulations: 30
  provenance:
    date: '2026-12-15'
    command: ehbench tune experiments/comparison.yaml --controller pid --rule simc
    spec: comparison
    rig_preset: paper
    rig_digest: 3383d4f29adc91ed
