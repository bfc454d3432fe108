# The held-moment threshold of studies/threshold_convergence_continuous.yaml (continuous wall shear) at 24 cells per
# d (docs/validation.md §9.5), a third refinement beyond 12 and 16. The bracket is tight (1.94 % of its upper end), so
# two runs side by side close the search. It was first set at [0.0546, 0.0557], around the root that the 8/12/16
# sequence predicted (θ_c 0.07927 / 0.07782 / 0.07722, observed order 1.5: r_c ≈ 0.0552); both ends stayed
# (D_m = −0.0110 / −0.00074), so the root lies just above 0.0557 and the bracket was moved up by one width.
#   mics-study run studies/threshold_convergence_continuous_24.yaml     (2 runs side by side, ≈ 17 min on 2 cores; the
#   row in docs/validation.md §9.5 took 3: the first bracket's two ends, then the new upper end)
name: threshold_convergence_continuous_24
study_type: threshold_search
description: Held-moment θ_c at 24 cells per diameter with the continuous wall shear.
case:
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # Δt = min(C Δx/√(ΔP/ρ_f), κ Δx²/ν) [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  cells_per_diameter: 24        # d/Δx [1]
  wall_shear: continuous        # [choice] (docs/method.md §8b)
  forcing:
    protocol: hold_release
    release_window: 1.0         # W [√(d/g)]: not used by the criterion
search:
  lower: 0.0557                 # r = ΔP/(ρ_s g d) [1]
  upper: 0.0568
  relative_tolerance: 0.02      # θ_c to 2 % (the interpolated root is finer)
  criterion: held_moment
  method: interpolation
execution:
  jobs: 2
  timeout: 5400                 # [s] per case
