# The idealised simulator world: f1tenth_gym (branch v1.0.0) defaults, as the thesis's
# "Simulation" OPE baseline (§4.1.1; thesis_code_differences.md §6). Every key is optional except `type`;
# the values below are the defaults (see include/f1ope/sim/world_config.hpp).
type: sim
physics:
  dt_s: 0.01        # [s] physics step (gym timestep), RK4
  substeps: 5       # physics steps per agent step -> agent at 20 Hz
episode:
  max_steps: 250    # Eq. 3.5 truncation (t = 0..249)
vehicle:            # f1tenth_gym default_config
  mu: 1.0489
  C_Sf: 4.718
  C_Sr: 5.4562
  lf: 0.15875
  lr: 0.17145
  h: 0.074
  m: 3.74
  I: 0.04712
  s_min: -0.4189
  s_max: 0.4189
  sv_min: -3.2
  sv_max: 3.2
  v_switch: 7.319
  a_max: 9.51
  v_min: -5.0
  v_max: 20.0
  width: 0.31
  length: 0.58
lidar:              # gym ScanSimulator2D: 1080 beams over 4.7 rad
  num_beams: 1080
  angle_min_deg: -134.64508185574346  # = -2.35 rad
  angle_increment_deg: 0.2495738310579119  # = 4.7 rad / 1079
  max_range_m: 30.0
  range_noise_std_m: 0.01
termination:
  cone: thesis        # thesis (Eq. 3.5 as written) | thesis-code (rays 17..35, shifted weights)
  threshold_m: 0.3    # cos(theta_i) * d_i < threshold terminates
  half_angle_deg: 50  # cone half angle (thesis rule)
  body_collision: true  # the 0.31 x 0.58 m body touching the map ends the episode
