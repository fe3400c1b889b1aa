# Pure Pursuit agent pure_pursuit2_0.65_1.2_centerline_0.3_0.5 (follows the centerline).
family: PP
parameters:
  raceline: centerline
  speed_scale: 0.65
  lookahead_m: 1.2
