# W-convergence of the horizon-free threshold (docs/method.md §8d): the hold_release search of the main job's first
# grain (d = 1 cm, s = 2.5, ν = 1e-3 m²/s, D_gr = 2.45, 8 cells per d) for release windows W = 5, 10, 20 and 40 √(d/g).
# θ_c is converged in W when it stops changing as W grows.
#   mics-study run studies/threshold_window.yaml        (4 groups × ≈ 9 runs, ≈ 10 min on 2 cores)
name: threshold_window
study_type: threshold_search
description: θ_c of the hold_release protocol against the release window W.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # Δt = min(C Δx/√(ΔP/ρ_f), κ Δx²/ν) [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  forcing:
    protocol: hold_release
sweep:
  axes:
    - path: forcing.release_window   # W [√(d/g)]
      values: [5.0, 10.0, 20.0, 40.0]
search:
  lower: 0.03
  upper: 0.15
  relative_tolerance: 0.02
execution:
  jobs: 2
  timeout: 1800
