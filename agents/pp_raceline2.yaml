# Pure Pursuit agent pure_pursuit2_0.6_1.0_raceline2_0.3_0.5 (thesis evaluation agent).
family: PP
parameters:
  raceline: raceline2        # raceline1..raceline8 or centerline (resolved by the track)
  speed_scale: 0.6           # scaling of the raceline speed profile (Table 3.3: 0.3-1.0)
  lookahead_m: 1.0           # lookahead distance L [m] (0.3-1.4: Table 3.3 says 0.5, the eval set uses 0.3)
sigma:
  steer_rad: 0.03
  speed_mps: 0.1
