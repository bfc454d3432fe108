# Grid convergence of the horizon-free threshold (docs/method.md §8d): the main job's first grain (d = 1 cm,
# s = 2.5, ν = 1e-3 m²/s, D_gr = 2.45, W = 10 √(d/g)) at 8, 12 and 16 cells per d; table threshold_convergence
# gives the Richardson extrapolation and the GCI of θ_c. The bracket is set around the 8-cell result
# (r_c in [0.1238, 0.1256]); the cost of a run grows as (cells per d)⁴ (Δt viscosity-limited).
#   mics-study run studies/threshold_convergence.yaml     (3 groups × ≈ 6 runs, ≈ 30 min on 2 cores)
name: threshold_convergence
study_type: threshold_search
description: θ_c of the hold_release protocol at 8, 12 and 16 cells per diameter.
case:
  time_step: null               # [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  forcing:
    protocol: hold_release
    release_window: 10.0        # W [√(d/g)]
sweep:
  axes:
    - path: cells_per_diameter  # d/Δx [1]
      values: [8, 12, 16]
search:
  lower: 0.11
  upper: 0.14
  relative_tolerance: 0.02
execution:
  jobs: 2
  timeout: 3600
