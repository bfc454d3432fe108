# Grid convergence of the main job's threshold with the continuous wall shear (docs/validation.md §9.5): the same
# study as threshold_convergence.yaml (first grain, d = 1 cm, s = 2.5, ν = 1e-3 m²/s, held-moment criterion, 6, 8,
# 12 and 16 cells per d), with `wall_shear: continuous` — the wall shear of partly covered cells continuous in the
# surface position instead of the per-cell model (the default until docs/validation.md §7.0; docs/method.md §8b).
# The cell model's 8-cell θ_c is an outlier of an oscillating sequence; this study measures whether the continuous model converges monotonically.
#   mics-study run studies/threshold_convergence_continuous.yaml     (4 groups × 4 runs, 8 min 21 s on 2 cores)
name: threshold_convergence_continuous
study_type: threshold_search
description: Held-moment θ_c at 6, 8, 12 and 16 cells per diameter with the continuous wall shear.
case:
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # Δt = min(C Δx/√(ΔP/ρ_f), κ Δx²/ν) [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  wall_shear: continuous        # [choice] the wall shear continuous in the surface position (docs/method.md §8b)
  forcing:
    protocol: hold_release
    release_window: 1.0         # W [√(d/g)]: not used by the criterion
sweep:
  axes:
    - path: cells_per_diameter  # d/Δx [1]
      values: [6, 8, 12, 16]
search:
  lower: 0.045                  # r = ΔP/(ρ_s g d) [1] (8 cells per d: r_c = 0.0571)
  upper: 0.075
  relative_tolerance: 0.02      # θ_c to 2 % (the interpolated root is finer)
  criterion: held_moment
  method: interpolation         # next r: the interpolated root of D_m ± 0.4 × tolerance, run side by side
execution:
  jobs: 2
  timeout: 3600                 # [s] per case
