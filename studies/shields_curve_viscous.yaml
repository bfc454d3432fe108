# The most viscous grain of the Shields curve (ν = 5e-3 m²/s, D_gr = 0.84) searched in a wider bracket, r from 0.1
# to 1.2, in case studies/shields_curve.yaml's [0.02, 0.4] does not hold its root. (With the former left_pocket
# criterion, W = 10 √(d/g), it did not: that grain only left its pocket at r ≈ 0.40.) Same protocol, criterion and
# settings otherwise.
#   mics-study run studies/shields_curve_viscous.yaml     (≈ 6 runs, ≈ 3 min on 2 cores)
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
    release_window: 1.0         # W [√(d/g)]: not used by the criterion
search:
  lower: 0.1                    # r = ΔP/(ρ_s g d) [1]
  upper: 1.2
  relative_tolerance: 0.02      # θ_c to 2 %
  criterion: held_moment
  method: interpolation
execution:
  jobs: 2
  timeout: 3600
