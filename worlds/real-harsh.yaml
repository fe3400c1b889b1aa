# Gap-severity family, harsh end: the emulated car of worlds/real.yaml on a slipperier floor with
# a stronger understeer, a weaker drivetrain and more battery sag. Timing, sensors and
# localisation are those of worlds/real.yaml (the defaults); only physical parameters differ
# (docs/worlds.md, "Gap-severity family").
type: real
tyre:
  mu_scale: 0.55          # mu = 0.58 (BayesRace's F1/10 set: 0.52-0.7)
  front_mu_rel: 0.36      # front peak friction / rear (front mu 0.21)
  front_cs_rel: 0.34      # front cornering stiffness / C_Sf (steering compliance)
drivetrain:
  accel_max_mps2: 4.5
  brake_max_mps2: 5.0
  rolling_resistance: 0.04
  battery_sag_rel: 0.15
