# The most viscous grain of the Shields curve (ν = 5e-3 m²/s, D_gr = 0.84): studies/shields_curve.yaml's bracket
# [0.02, 0.4] did not bracket it (the grain did not leave its pocket within W = 10 √(d/g) even at r = 0.4,
# θ = 0.56), so it is searched here between r = 0.4 and 1.2. Same protocol and settings otherwise.
#   mics-study run studies/shields_curve_viscous.yaml     (≈ 9 runs, ≈ 5 min on 2 cores)
name: shields_curve_viscous
study_type: threshold_search
description: Horizon-free θ_c of the most viscous grain of the Shields curve.
case:
  time_step: null               # [s]
  courant_number: 0.02          # [1]
  kinematic_viscosity: 5.0e-3   # ν [m²/s]
  forcing:
    protocol: hold_release
    max_hold_time: 600.0        # [√(d/g)]
search:
  lower: 0.4
  upper: 1.2
  relative_tolerance: 0.02
execution:
  jobs: 2
  timeout: 3600
