# Follow-the-Gap agent StochasticContinousFTGAgent_0.5_2_0.7_0.03_0.1_5.0_0.3_0.5 (a "fast FTG"
# evaluation agent of the thesis, Table 3.4). Units are in the key names.
family: ftg
parameters:
  gap_blocker: 2              # rays blocked next to every blocked ray (Table 3.2: 0-10)
  horizon_m: 7.0              # initial horizon [m] (2-8)
  speed_coefficient_m: 5.0    # speed division coefficient k [m] (4-12; the thesis names carry k/10)
sigma:                        # truncated-normal std of the delta actions (thesis_code_differences.md)
  steer_rad: 0.03
  speed_mps: 0.1
limits:
  max_delta: 0.3              # |delta| cap for steering [rad] and speed [m/s]
  v_min_mps: 0.5
  v_max_mps: 5.0
