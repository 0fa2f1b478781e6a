# ehbench tune experiments/comparison.yaml --controller pid --rule min-itae
controller:
  kind: pid
  Kp: 2.259014077539678e-06
  Ki: 0.0007719639010815244
  Kd: 2.4084234590634847e-09
  tau_d: 0.001
tuning:
  method: minimum ITAE over the PID shape (Ti = Kp/Ki, Td = Kd/Kp), each shape at the largest gain meeting
    gain margin 2 and delay margin 1 sample by simulation; zero steady-state error and no sustained oscillation
    at the nominal gains; grid, then Nelder-Mead (ehbench.tune)
  objective_itae_Ns2: 0.6179696211075598
  Ti_s: 0.0029263208737802257
  Td_s: 0.0010661391989582156
  gain_x_Kp0: 0.49999999999999983
  gain_capped: false
  criteria:
    steady_state_error_frac: 7.807406380874454e-05
    steady_state_error_bound: 0.002
    oscillation_count: 0.0
    oscillation_count_bound: 2
    status: ok
    gain_margin_required: 2.0
    gain_margin_met: 2.0
    at_gain_margin:
      status: ok
      oscillation_count: 2.0
    delay_margin_required_samples: 1.0
    with_extra_delay:
      status: ok
      oscillation_count: 2.0
    feasible: true
  checks:
    gain_margin_between:
    - 2.0
    - 2.005422550100405
    itae_with_gains_scaled:
      x0.5: 2.1991601732801316
      x0.71: 1.0599403521132
      x0.84: 0.8171335172580206
  grid_best:
    Ti_s: 0.0031622776601683794
    Td_s: 0.001
    gain_x_Kp0: 0.5081891574554763
    objective_itae_Ns2: 0.6416254298656054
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
    shapes: 57
    simulations: 1193
    converged: true
    message: Optimization terminated successfully.
  provenance:
    date: '2026-12-15'
    command: ehbench tune experiments/comparison.yaml --controller pid --rule min-itae
    spec: comparison
    rig_preset: paper
    rig_digest: 6da9e2be8da820ca
