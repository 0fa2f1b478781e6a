# ehbench tune experiments/comparison.yaml --controller pid --rule min-itae
controller:
  kind: pid
  Kp: 2.359051351035701e-06
  Ki: 0.001273372521440462
  Kd: 1.1024941760205741e-08
  tau_d: 0.001
tuning:
  method: minimum ITAE over the PID shape (Ti = Kp/Ki, Td = Kd/Kp), each shape at the largest gain meeting
    gain margin 2 and delay margin 1 sample by simulation; zero steady-state error and no sustained oscillation
    at the nominal gains; grid, then Nelder-Mead (ehbench.tune)
  objective_itae_Ns2: 0.21654581607580137
  Ti_s: 0.00185260111343309
  Td_s: 0.004673464083503494
  gain_x_Kp0: 0.5221368912137068
  gain_capped: false
  criteria:
    steady_state_error_frac: 8.668432603019482e-05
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
    - 2.005422550100405
    - 2.0108598022256055
    itae_with_gains_scaled:
      x0.5: 1.6193530155393572
      x0.71: 0.45408515178740066
      x0.84: 0.2969173989340368
  grid_best:
    Ti_s: 0.0031622776601683794
    Td_s: 0.0031622776601683794
    gain_x_Kp0: 0.5913923554921704
    objective_itae_Ns2: 0.318572514286554
  optimiser:
    criteria:
      ss_tol: 0.002
      max_oscillations: 2
      gain_margin: 2.0
      delay_margin: 1.0
      margin_bisections: 5
    k_ref: 750.0
    log_ti_grid:
    - -3.5
    - -1.5
    - 0.5
    log_td_grid:
    - -4.0
    - -2.0
    - 0.5
    gain_top: 2.0
    gain_ratio: 1.4142135623730951
    gain_steps: 20
    gain_bisections: 6
    xatol: 0.01
    fatol: 0.005
    maxfev: 80
    penalty: 100.0
    infeasible_cost: 1000.0
    shapes: 84
    simulations: 1531
    converged: true
    message: Optimization terminated successfully.
  provenance:
    date: '2026-12-15'
    command: ehbench tune experiments/comparison.yaml --controller pid --rule min-itae
    spec: comparison
    rig_preset: paper
    rig_digest: 3383d4f29adc91ed
