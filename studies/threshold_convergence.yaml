# Grid convergence of the main job's threshold (criterion held_moment, docs/method.md §8d): the first grain
# (d = 1 cm, s = 2.5, ν = 1e-3 m²/s, D_gr = 2.45) at 6, 8, 12 and 16 cells per d. Each run holds the grain until
# the flow is steady and reads its steady moment balance D_m about the downstream contact; the search closes a 2 %
# bracket around the root of D_m(r) by interpolation and reports the interpolated root. Table threshold_convergence gives the
# Richardson extrapolation and the GCI of the interpolated θ_c from the three finest grids. The release window is
# short (1 √(d/g)) because the criterion does not use the release. A 16-cell hold costs ≈ 16× an 8-cell one
# ((cells per d)⁴ with a viscosity-limited Δt).
#   mics-study run studies/threshold_convergence.yaml     (4 groups × ≈ 4 runs, ≈ 15 min on 2 cores)
name: threshold_convergence
study_type: threshold_search
description: Held-moment θ_c at 6, 8, 12 and 16 cells per diameter.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # Δt = min(C Δx/√(ΔP/ρ_f), κ Δx²/ν) [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  forcing:
    protocol: hold_release
    release_window: 1.0         # W [√(d/g)]: not used by the criterion
sweep:
  axes:
    - path: cells_per_diameter  # d/Δx [1]
      values: [6, 8, 12, 16]
search:
  lower: 0.045                  # r = ΔP/(ρ_s g d) [1] (8 cells per d: r_c = 0.0576)
  upper: 0.075
  relative_tolerance: 0.02      # θ_c to 2 % (the interpolated root is finer)
  criterion: held_moment
  method: interpolation         # next r: the interpolated root of D_m ± 0.4 × tolerance, run side by side
execution:
  jobs: 2
  timeout: 3600                 # [s] per case
