# Grid convergence of the "leaves its pocket within W = 10 √(d/g)" threshold (left_pocket, docs/method.md §8d):
# d = 1 cm, s = 2.5, ν = 1e-3 m²/s, D_gr = 2.45, at 6, 8, 12 and 16 cells per d. Kept for docs/validation.md §9.5:
# this threshold is NOT grid-converged (it rises with the resolution); the held-moment threshold of
# studies/threshold_convergence.yaml is. Its table threshold_convergence
# gives the Richardson extrapolation and the GCI of θ_c from the three finest. A 16-cell run costs ≈ 16× an 8-cell
# one (the cost grows as (cells per d)⁴ with a viscosity-limited Δt): the 16-cell search alone takes ≈ 35 min.
#   mics-study run studies/threshold_convergence_window10.yaml     (4 groups × ≈ 9 runs, ≈ 1 h on 2 cores)
name: threshold_convergence_window10
study_type: threshold_search
description: θ_c of the hold_release protocol at 6, 8, 12 and 16 cells per diameter.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  forcing:
    protocol: hold_release
    release_window: 10.0        # W [√(d/g)]
sweep:
  axes:
    - path: cells_per_diameter  # d/Δx [1]
      values: [6, 8, 12, 16]
search:
  lower: 0.10
  upper: 0.30
  relative_tolerance: 0.02
execution:
  jobs: 2
  timeout: 3600
