# Follow-the-Gap agent StochasticContinousFTGAgent_1.0_1_0.2_0.03_0.1_5.0_0.3_0.5 (slow, short horizon).
family: FTG
parameters:
  gap_blocker: 1
  horizon_m: 2.0
  speed_coefficient_m: 10.0
