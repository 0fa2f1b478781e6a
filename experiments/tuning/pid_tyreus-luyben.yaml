# ehbench tune experiments/comparison.yaml --controller pid --rule tyreus-luyben
controller:
  kind: pid
  Kp: 4.0736723345306495e-06
  Ki: 0.00016996598174683273
  Kd: 7.044447711071566e-09
  tau_d: 0.001
tuning:
  method: 'Tyreus-Luyben PID (Tyreus and Luyben 1992): Kc = Ku/2.2, tau_I = 2.2 Pu, tau_D = Pu/6.3 from
    the ultimate-gain test'
  rule: tyreus-luyben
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
  Kc_A_per_N: 4.0736723345306495e-06
  tau_I_s: 0.023967574526757095
  tau_D_s: 0.0017292622313677558
  tau_c_s: nan
  tau_c_tried: []
  overshoot_pct: 0.9233860372298598
  objective_itae_Ns2: 1.1200448661115554
  criteria:
    steady_state_error_frac: 7.687474823454371e-05
    steady_state_error_bound: 0.002
    oscillation_count: 0.0
    oscillation_count_bound: 2
    status: ok
    gain_margin_required: 2.0
    gain_margin_met: 1.6457554781539652
    at_gain_margin:
      status: ok
      oscillation_count: 118.0
    delay_margin_required_samples: 1.0
    with_extra_delay:
      status: ok
      oscillation_count: 23.0
    feasible: false
  checks:
    gain_margin_between:
    - 1.6457554781539652
    - 1.650217573920618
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
    rig_digest: 3383d4f29adc91ed
