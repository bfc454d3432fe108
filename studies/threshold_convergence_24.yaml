# The held-moment threshold of studies/threshold_convergence.yaml at 24 cells per d (docs/validation.md §9.5), for a
# third refinement beyond 12 and 16. A 24-cell hold costs ≈ 80× an 8-cell one, so the bracket is set tight around the
# expected root (r_c = 0.0554 / 0.0557 at 12 / 16 cells per d): its width is 1.96 % of the upper end, so two runs
# (side by side) close the search if they straddle the root. Otherwise the search says which end to move, and the two
# D_m values still locate the root.
#   mics-study run studies/threshold_convergence_24.yaml     (2 runs, ≈ 25 min on 2 cores)
name: threshold_convergence_24
study_type: threshold_search
description: Held-moment θ_c at 24 cells per diameter.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # Δt = min(C Δx/√(ΔP/ρ_f), κ Δx²/ν) [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  cells_per_diameter: 24        # d/Δx [1]
  forcing:
    protocol: hold_release
    release_window: 1.0         # W [√(d/g)]: not used by the criterion
search:
  lower: 0.0551                 # r = ΔP/(ρ_s g d) [1]
  upper: 0.0562
  relative_tolerance: 0.02      # θ_c to 2 % (the interpolated root is finer)
  criterion: held_moment
  method: interpolation
execution:
  jobs: 2
  timeout: 5400                 # [s] per case
