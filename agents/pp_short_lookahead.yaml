# Pure Pursuit agent pure_pursuit2_0.4_0.3_raceline4_0.3_0.5: the oscillating short-lookahead
# agent that simulation overestimates (thesis §5.2.1).
family: PP
parameters:
  raceline: raceline4
  speed_scale: 0.4
  lookahead_m: 0.3
