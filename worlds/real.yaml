# The emulated real F1TENTH car. The sim-to-real gap emerges from the effects below (thesis
# §3.1.2, Fig. 3.4, §5.2.1); nothing is scripted. Every key is optional except `type`; the values
# below are the defaults (include/f1ope/sim/world_config.hpp documents each field).
type: real
physics:
  dt_s: 0.005       # [s] finer physics step: sensor events and emissions fall between ticks
  substeps: 10      # agent at 20 Hz
episode:
  max_steps: 250
lidar:              # Hokuyo-like scan, cast on the map
  num_beams: 1080
  angle_min_deg: -134.64508185574346  # = -2.35 rad
  angle_increment_deg: 0.2495738310579119  # = 4.7 rad / 1079
  max_range_m: 30.0
  range_noise_std_m: 0.02   # (d) range noise [m]
termination:
  cone: thesis
  threshold_m: 0.3
  half_angle_deg: 50
  body_collision: true
latency:            # (a) state estimate -> action emission
  median_s: 0.060   # lognormal median [s]: scan -> ROS 2 stack -> VESC command (docs/worlds.md)
  sigma_log: 0.30   # std of log latency
  spike_prob: 0.04  # chance per step of a large spike (scheduling / executor stalls)
  spike_min_s: 0.15 # spike ~ U(min, max) [s]
  spike_max_s: 0.30
sensors:            # (b, d) best-effort sensors; observations hold the latest sample of each
  lidar_hz: 35.0
  lidar_jitter_s: 0.004     # each scan period +- U(jitter)
  imu_hz: 100.0
  odom_hz: 50.0
  dropout_max_prob: 0.003   # beam returns max range
  dropout_zero_prob: 0.00003  # beam returns 0: no/invalid echo (a 0 inside the safety cone stops the car: ~10% of episodes)
  gyro_std: 0.02            # [rad/s]
  gyro_bias_std: 0.01       # [rad/s] per episode
  odom_speed_std: 0.02      # [m/s]
  odom_speed_scale_std: 0.02  # wheel-radius error per episode (relative)
  odom_slip_gain: 0.02      # [s] wheel over-read per m/s^2 (slip)
  omega_source: odom        # odom (v tan(servo)/wheelbase, odometry-like, DECISIONS.md) | imu
  filter_yaw_source: imu    # heading of the particle filter's odometry: imu (gyro, EKF-fused) | odom
                            # (servo); the understeering car's servo rate overstates the yaw rate
                            # 2-3x in the front slides (docs/worlds.md)
  filter_odom_extrapolation: true  # predict the filter to the scan stamp (latest odometry
                            # extrapolated, a tf lookup), not to the up to 20 ms older odom sample
actuators:          # (e) first-order lags in front of the gym controller
  steer_tau_s: 0.05
  speed_tau_s: 0.12
  steer_deadband_rad: 0.003  # servo dead band: ~3 us of the +-500 us pulse range for +-0.42 rad
tyre:               # (f) saturating lateral tyre force, lower grip, understeering grip balance
  model: pacejka    # pacejka | linear
  mu_scale: 0.60    # mu = 0.60 * 1.0489 = 0.63 (rear axle; BayesRace F1/10 sets 0.52-0.7)
  C: 1.3
  D: 1.0
  E: 0.3
  front_mu_rel: 0.42      # front-axle peak friction / rear (front mu 0.26): the front saturates first (understeer,
                          # "drifts to the outside of curves", thesis §5.2.1); docs/worlds.md
  front_cs_rel: 0.40      # front effective cornering stiffness / C_Sf: steering compliance
  load_sensitivity: 0.3   # friction loss per relative wheel-load change (Pacejka p_Dy2 ~ -0.3)
  track_m: 0.29           # track width [m] (Traxxas Slash 4x4 chassis)
  roll_share_front: 0.65  # front share of the lateral load transfer (roll stiffness)
drivetrain:         # (g) motor/ESC limits and resistances (the gym: 9.51 m/s^2 both ways, no drag)
  accel_max_mps2: 6.0     # drive limit: VESC current limit and 4WD traction (mu g = 7.7 m/s^2)
  brake_max_mps2: 6.0     # ESC brake-current limit
  rolling_resistance: 0.03  # c_rr: rolling + drivetrain friction / weight
  drag_area_m2: 0.02      # C_d A: 1:10 body, C_d ~ 0.8, frontal area ~ 0.025 m^2
  speed_max_mps: 5.04     # VESC speed_max 23250 ERPM / speed_to_erpm_gain 4614
  battery_sag_rel: 0.08   # per-episode pack voltage under load ~ U(0.92, 1) of full (3S LiPo)
localization:       # (c) pose estimate
  model: mcl        # mcl (particle filter on lidar + odometry) | noise (correlated-noise fallback)
  pos_std_m: 0.03   # noise model: OU std [m] at standstill
  yaw_std_rad: 0.02
  corr_time_s: 0.3
  speed_gain: 0.3   # std * (1 + gain * |v|)
  mcl:              # particle filter; unset keys keep the defaults of MclConfig
                    # (include/f1ope/sim/localization.hpp), e.g.
    # num_particles: 64
    # num_beams_used: 16
    # sigma_hit_m: 0.1
    # squash_factor: 2.2
    # alpha1: 0.05      # odometry motion-model noise (Probabilistic Robotics Table 5.6)
    # alpha2: 0.05
    # alpha3: 0.05
    # alpha4: 0.01
    # alpha_lateral: 0.1  # sideways noise sqrt(0.1) |trans|: wheel odometry misses slides
    # dispersion_x_m: 0.01
    # dispersion_y_m: 0.005
    # dispersion_theta_rad: 0.01
    # init_std_xy_m: 0.15
    # init_std_theta_rad: 0.1
car_instance: 0     # 0 = nominal car; k >= 1: parameters drawn around it from seed k
car_spread:         # relative spreads of the car instances (uniform +-)
  mu_rel: 0.08
  cs_rel: 0.10
  mass_rel: 0.05
  inertia_rel: 0.10
  steer_offset_rad: 0.015
  tau_rel: 0.25
  odom_scale_rel: 0.03
