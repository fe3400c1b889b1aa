# Gap-severity family, mild end: the emulated car of worlds/real.yaml with a nearly neutral grip
# balance, more friction and a stronger drivetrain, i.e. closer to the idealised simulator.
# Timing, sensors and localisation are those of worlds/real.yaml (the defaults); only physical
# parameters differ (docs/worlds.md, "Gap-severity family").
type: real
tyre:
  mu_scale: 0.80          # mu = 0.84
  front_mu_rel: 0.75      # front peak friction / rear
  front_cs_rel: 0.75      # front cornering stiffness / C_Sf (steering compliance)
drivetrain:
  accel_max_mps2: 7.5
  brake_max_mps2: 7.5
  battery_sag_rel: 0.04
