# The bad-input corpus (tests/test_bad_inputs.py): each entry runs `ehbench ARGS` in a fresh
# directory holding FILE (and WITH); {file} stands for FILE. Expected: exit EXIT, one line on stderr
# `ehbench: error: MESSAGE` (exact; {file} substituted), nothing on stdout, nothing written.
# setup: directory (FILE is an empty directory 'adir'), readonly_dir ('ro', immutable).
# subprocess: run in a child process with a timeout (inputs that once hung libhdf5).
- file: binary_spec.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: is a binary file (byte 0x80 at offset 128 is not UTF-8), expected a YAML spec'
  exit: 2
- file: comment_only.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: expected a mapping at the top level'
  exit: 2
- file: dup_nested.yaml
  args:
  - validate
  - '{file}'
  message: 'rig.preset: duplicate key (lines 2 and 2)'
  exit: 2
- file: dup_top.yaml
  args:
  - validate
  - '{file}'
  message: 'name: duplicate key (lines 1 and 6)'
  exit: 2
- file: empty.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: expected a mapping at the top level'
  exit: 2
- file: group_bad_key.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.a.vary.plant.k_o: expected a dotted key starting with one of rig, controller, reference, sim, got ''plant.k_o'' (line 7)'
  exit: 2
- file: group_bad_mode.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.a.mode: ''spiral'' is not one of grid, zip, one_at_a_time (line 7)'
  exit: 2
- file: group_empty_list.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.a.vary.controller.k_o: is an empty list (an empty grid) (line 7)'
  exit: 2
- file: group_unknown_key.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.a.sweep: unknown key (expected one of description, mode, vary, set, kind, noise) (line 7)'
  exit: 2
- file: group_zip_lengths.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.a.vary: zip needs lists of equal length, got controller.k_o: 2, sim.Ts: 1 (line 9)'
  exit: 2
- file: groups_empty.yaml
  args:
  - validate
  - '{file}'
  message: 'groups: is empty (leave it out to run the base case alone) (line 6)'
  exit: 2
- file: groups_list.yaml
  args:
  - validate
  - '{file}'
  message: 'groups: expected a mapping of group name -> group, got [''a'', ''b''] (line 6)'
  exit: 2
- file: huge_grid.yaml
  args:
  - validate
  - '{file}'
  message: 'groups: expand to 100000000 cases, more than the limit of 1000000 (groups.big: 100000000; --max-cases N raises the limit) (line 6)'
  exit: 2
- file: huge_monte_carlo.yaml
  args:
  - validate
  - '{file}'
  message: 'groups: expand to 100000000 cases, more than the limit of 1000000 (groups.mc: 100000000; --max-cases N raises the limit) (line 6)'
  exit: 2
- file: huge_sobol.yaml
  args:
  - validate
  - '{file}'
  message: 'groups: expand to 33554432 cases, more than the limit of 1000000 (groups.s: 33554432; --max-cases N raises the limit) (line 6)'
  exit: 2
- file: kind_controller.yaml
  args:
  - validate
  - '{file}'
  message: 'controller.kind: ''pidd'' is not one of nlc, pid, lsfi, smc, nlc_pl, nlc_lf, position_pi (line 3)'
  exit: 2
- file: kind_reference.yaml
  args:
  - validate
  - '{file}'
  message: 'reference.kind: ''ramp'' is not one of smooth_step, tanh, pulse, sine, chirp, blocks, sine_blocks (line 4)'
  exit: 2
- file: mc_bad_dist.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.mc.sample.controller.k_o.dist: ''cauchy'' is not one of normal, uniform, lognormal, truncated_normal (line 12)'
  exit: 2
- file: mc_missing_n.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.mc.n: missing (a monte_carlo group needs its n) (line 7)'
  exit: 2
- file: model_from_missing_file.yaml
  args:
  - validate
  - '{file}'
  message: 'controller.model.from_file: ''nowhere.model.yaml'' is not a file (line 3)'
  exit: 2
- file: name_empty.yaml
  args:
  - validate
  - '{file}'
  message: 'name: expected a non-empty string, got '''' (line 1)'
  exit: 2
- file: preset_unknown.yaml
  args:
  - validate
  - '{file}'
  message: 'rig.preset: ''papr'' is not one of paper, ideal (line 2)'
  exit: 2
- file: range_Ts_negative.yaml
  args:
  - validate
  - '{file}'
  message: 'sim.Ts: -0.001 is not > 0.0 [s] (line 5)'
  exit: 2
- file: range_duration_zero.yaml
  args:
  - validate
  - '{file}'
  message: 'sim.duration: 0.0 is not > 0.0 [s] (line 5)'
  exit: 2
- file: range_p_R_above_p_S.yaml
  args:
  - validate
  - '{file}'
  message: 'rig.supply.p_R: 30000000.0 is not < p_S = 20700000.0 [Pa] (line 2)'
  exit: 2
- file: sampled_bad_metric.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.mc.metrics[0]: ''speed'' is not a metric (one of lag_s, lag_10_s, lag_90_s, overshoot_pct, overshoot_target_pct, undershoot_pct, peak_time_s, rise_time_s, ref_rise_time_s, settling_time_s, steady_state_error_N, max_error_N, iae_transition_Ns, oscillates, band_exits, peak_current_mA, max_travel_mm, iae_Ns, rms_error_N, oscillation_count, chatter_rate_hz, lag_s_down, lag_10_s_down, lag_90_s_down, overshoot_pct_down, overshoot_target_pct_down, undershoot_pct_down, peak_time_s_down, rise_time_s_down, ref_rise_time_s_down, settling_time_s_down, steady_state_error_N_down, max_error_N_down, iae_transition_Ns_down, oscillates_down, band_exits_down, peak_current_mA_down, max_travel_mm_down, iae_Ns_down, rms_error_N_down, oscillation_count_down, chatter_rate_hz_down) (line 11)'
  exit: 2
- file: sobol_n_not_pow2.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.s.n: sobol needs a power of 2 base samples (64, 128, ...), got 100 (line 10)'
  exit: 2
- file: syntax_colon.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: line 1 is not valid YAML'
  exit: 2
- file: syntax_tab.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: line 7 is not valid YAML'
  exit: 2
- file: syntax_unclosed.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: line 6 is not valid YAML'
  exit: 2
- file: top_list.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: expected a mapping at the top level'
  exit: 2
- file: top_scalar.yaml
  args:
  - validate
  - '{file}'
  message: '{file}: expected a mapping at the top level'
  exit: 2
- file: type_bool_number.yaml
  args:
  - validate
  - '{file}'
  message: 'controller.k_o: expected a number or a quantity string in [1/s], got True (line 3)'
  exit: 2
- file: type_k_o_list.yaml
  args:
  - validate
  - '{file}'
  message: 'controller.k_o: expected a number or a quantity string in [1/s], got [1, 2] (line 3)'
  exit: 2
- file: type_rig_scalar.yaml
  args:
  - validate
  - '{file}'
  message: 'rig: expected a mapping, got 3 (line 2)'
  exit: 2
- file: type_substeps_float.yaml
  args:
  - validate
  - '{file}'
  message: 'sim.substeps: expected an integer, got 2.5 (line 5)'
  exit: 2
- file: unit_Ts_m.yaml
  args:
  - validate
  - '{file}'
  message: 'sim.Ts: ''1 m'' has units of m but [s] is expected (line 5)'
  exit: 2
- file: unit_garbage.yaml
  args:
  - validate
  - '{file}'
  message: 'controller.k_o: cannot read ''fast'' as a quantity in [1/s] (line 3)'
  exit: 2
- file: unit_k_o_kg.yaml
  args:
  - validate
  - '{file}'
  message: 'controller.k_o: ''750 kg'' has units of kg but [1/s] is expected (line 3)'
  exit: 2
- file: unknown_rig_key.yaml
  args:
  - validate
  - '{file}'
  message: 'rig.pump: unknown key (expected one of actuator, valve, specimen, friction, supply, sensors) (line 2)'
  exit: 2
- file: unknown_top.yaml
  args:
  - validate
  - '{file}'
  message: 'grups: unknown key (expected one of name, description, rig, controller, reference, sim, controllers, groups) (line 6)'
  exit: 2
- file: huge_monte_carlo.yaml
  args:
  - run
  - '{file}'
  message: 'groups: expand to 100000000 cases, more than the limit of 1000000 (groups.mc: 100000000; --max-cases N raises the limit) (line 6)'
  exit: 2
  why: '1e8 cases: refused before expanding (was 2.9 GB resident)'
- file: huge_sobol.yaml
  args:
  - run
  - '{file}'
  - -o
  - out.h5
  message: 'groups: expand to 33554432 cases, more than the limit of 1000000 (groups.s: 33554432; --max-cases N raises the limit) (line 6)'
  exit: 2
  why: '5e7-point Sobol: refused before drawing'
- file: huge_grid.yaml
  args:
  - validate
  - '{file}'
  - --max-cases
  - '99999999'
  message: 'groups: expand to 100000000 cases, more than the limit of 99999999 (groups.big: 100000000; --max-cases N raises the limit) (line 6)'
  exit: 2
  why: just above a raised limit
- file: results_as_spec.h5
  args:
  - validate
  - '{file}'
  message: '{file}: is an HDF5 file (a results file?), expected a YAML spec'
  exit: 2
  why: 'issue 16: HDF5 file given as a spec'
- file: results_as_spec.h5
  args:
  - run
  - '{file}'
  message: '{file}: is an HDF5 file (a results file?), expected a YAML spec'
  exit: 2
- file: good.yaml
  args:
  - run
  - '{file}'
  - -o
  - good.h5/x.h5
  with:
  - good.h5
  - good.h5.sum
  message: '-o good.h5/x.h5: good.h5 is a file, not a directory'
  exit: 2
  why: 'issue 16: -o whose parent is a regular file'
- file: good.yaml
  args:
  - run
  - '{file}'
  - -o
  - ro/x.h5
  setup: readonly_dir
  message: '-o ro/x.h5: cannot write in ro (no write permission)'
  exit: 2
  why: 'issue 16: -o into a read-only directory'
- file: good.yaml
  args:
  - run
  - '{file}'
  - -o
  - adir
  setup: directory
  message: '-o adir: is a directory, expected a results file (.h5)'
  exit: 2
  why: -o that is a directory
- file: adir
  args:
  - validate
  - '{file}'
  setup: directory
  message: '{file}: is a directory, expected a YAML spec file'
  exit: 2
  why: a directory as the spec
- file: heap_signature.h5
  args:
  - metrics
  - '{file}'
  message: 'damaged results file {file}: cannot read /index and /metrics (Can''t synchronously read data (bad global heap collection signature))'
  exit: 2
- file: truncated.h5
  args:
  - metrics
  - '{file}'
  message: 'damaged results file {file}: global heap collection at byte 8192 runs past the end of the file'
  exit: 2
- file: superblock_zeroed.h5
  args:
  - metrics
  - '{file}'
  message: '{file}: cannot read it as HDF5 (Unable to synchronously open file (file signature not found))'
  exit: 2
- file: text_as_results.h5
  args:
  - metrics
  - '{file}'
  message: '{file}: cannot read it as HDF5 (Unable to synchronously open file (file signature not found))'
  exit: 2
- file: bad_sidecar.h5
  args:
  - metrics
  - '{file}'
  message: '{file}.sum: damaged checksum file (ValueError: md5); expected {"algorithm": "sha256", "accepted": [[digest, size], ...]}'
  exit: 2
- file: heap_signature.h5
  args:
  - show
  - '{file}'
  message: 'damaged results file {file}: cannot read the root attributes and /provenance (Can''t synchronously read data (bad global heap collection signature))'
  exit: 2
  why: 'issue 16: bad global heap collection signature (no sidecar)'
- file: heap_free_space.h5
  args:
  - metrics
  - '{file}'
  subprocess: true
  message: 'damaged results file {file}: bad free space in the global heap at byte 8208'
  exit: 2
  why: 'issue 16: libhdf5 loops forever on it (no sidecar: the heap scan)'
- file: heap_free_space.h5
  args:
  - show
  - '{file}'
  subprocess: true
  message: 'damaged results file {file}: bad free space in the global heap at byte 8208'
  exit: 2
- file: sum_heap_signature.h5
  args:
  - show
  - '{file}'
  message: 'damaged results file {file}: checksum mismatch (sha256 3f6bda84cd35..., recorded 0275cb6b73aa... in {file}.sum)'
  exit: 2
  why: external damage caught by the checksum before any HDF5 call
- file: sum_heap_free_space.h5
  args:
  - show
  - '{file}'
  message: 'damaged results file {file}: checksum mismatch (sha256 110ee288527e..., recorded 0275cb6b73aa... in {file}.sum)'
  exit: 2
  why: external damage caught by the checksum before any HDF5 call
- file: sum_truncated.h5
  args:
  - show
  - '{file}'
  message: 'damaged results file {file}: checksum mismatch (size 9037 bytes, recorded 18075 in {file}.sum)'
  exit: 2
  why: external damage caught by the checksum before any HDF5 call
- file: sum_superblock_zeroed.h5
  args:
  - show
  - '{file}'
  message: 'damaged results file {file}: checksum mismatch (sha256 a52f64188b57..., recorded 0275cb6b73aa... in {file}.sum)'
  exit: 2
  why: external damage caught by the checksum before any HDF5 call
- file: sum_heap_free_space.h5
  args:
  - metrics
  - '{file}'
  - --json
  subprocess: true
  message: 'damaged results file {file}: checksum mismatch (sha256 110ee288527e..., recorded 0275cb6b73aa... in {file}.sum)'
  exit: 2
- file: sum_heap_free_space.h5
  args:
  - report
  - '{file}'
  - -o
  - rep
  message: 'damaged results file {file}: checksum mismatch (sha256 110ee288527e..., recorded 0275cb6b73aa... in {file}.sum)'
  exit: 2
  why: report verifies too; nothing written
- file: only_journal.h5.journal
  args:
  - metrics
  - only_journal.h5
  message: 'only_journal.h5: no results file yet; 3 finished runs wait in its journal {file} (an interrupted run): `ehbench run` again commits them'
  exit: 2
  why: killed before the first commit
- file: baseline_syntax.json
  args:
  - regress
  - good.h5
  - --baseline
  - '{file}'
  with:
  - good.h5
  - good.h5.sum
  message: '{file}: not valid JSON (line 340: Expecting '':'' delimiter)'
  exit: 2
- file: baseline_not_ours.json
  args:
  - regress
  - good.h5
  - --baseline
  - '{file}'
  with:
  - good.h5
  - good.h5.sum
  message: '{file}: not an ehbench baseline (format != ''ehbench-baseline'')'
  exit: 2
- file: baseline_list.json
  args:
  - regress
  - good.h5
  - --baseline
  - '{file}'
  with:
  - good.h5
  - good.h5.sum
  message: '{file}: not an ehbench baseline (format != ''ehbench-baseline'')'
  exit: 2
- file: baseline_bad_tolerance.json
  args:
  - regress
  - good.h5
  - --baseline
  - '{file}'
  with:
  - good.h5
  - good.h5.sum
  message: '{file}: tolerances.default: expected dict, got ''tight'''
  exit: 2
- file: baseline_no_runs.json
  args:
  - regress
  - good.h5
  - --baseline
  - '{file}'
  with:
  - good.h5
  - good.h5.sum
  message: '{file}: runs: missing'
  exit: 2
- file: noise_seeds_zero.yaml
  args:
  - validate
  - '{file}'
  message: 'groups.a.noise.seeds: expected an integer >= 1, got 0 (line 8)'
  exit: 2
- file: noise_free_sensors.yaml
  args:
  - validate
  - '{file}'
  message: "groups.a.noise: 'a: k_o=500' has noise-free sensors (rig.sensors.p_noise, x_noise and F_noise are 0): every seed would give the same run (line 8)"
  exit: 2
- file: friction_model.yaml
  args:
  - validate
  - '{file}'
  message: 'rig.friction.model: ''coulomb'' is not one of (''tanh'', ''lugre'') (line 2)'
  exit: 2
- file: sign_rule.yaml
  args:
  - validate
  - '{file}'
  message: 'controller.sign_rule: ''next'' is not one of (''previous'', ''exact'') (line 3)'
  exit: 2
- file: fr_above_nyquist.yaml
  args:
  - run
  - '{file}'
  - -o
  - out.h5
  message: 'groups.response.frequencies[2]: 600 Hz is at or above the Nyquist frequency 500 Hz of the 1 kHz loop (sim.Ts = 1 ms), expected < 500 Hz (line 9)'
  exit: 2
- file: sine_few_samples.yaml
  args:
  - validate
  - '{file}'
  message: 'reference.frequency: 250 Hz has 4 samples per cycle in the 1 kHz loop (sim.Ts = 1 ms), expected >= 10 (f <= 100 Hz) (line 4)'
  exit: 2
- file: blocks_short_cycles.yaml
  args:
  - run
  - '{file}'
  message: 'reference.cycles[1]: 1 cycles at 10 Hz (100 ms) are shorter than the settling window 100 ms plus one cycle, expected >= 2 (line 4)'
  exit: 2
