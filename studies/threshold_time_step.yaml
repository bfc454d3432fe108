# The main job's threshold in the time step (docs/validation.md §7.5c): the second limit of its convergence.
#
# The main job (studies/threshold.yaml) for its first grain (ν = 1e-3 m²/s, 8 cells per d) at ν Δt/Δx² = 1/12
# (the main job's own Δt, the viscous limit), 1/24 and 1/48, with the default sub-grid time scale τ = Δt and with
# τ fixed at the main job's step, sub_grid_viscous_number K = 1/12 (τ = K Δx²/ν, docs/method.md §8b). Five groups of
# ≈ 6 runs; ≈ 15 minutes on 2 cores.
#   mics-study run studies/threshold_time_step.yaml && mics-study report runs/threshold_time_step
name: threshold_time_step
study_type: threshold_search
description: Held-moment θ_c of the main job's ν = 1e-3 grain at three time steps, with τ = Δt and with τ fixed.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # Δt = min(C Δx/√(ΔP/ρ_f), κ Δx²/ν) [s]; here the viscous limit binds
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  forcing:
    protocol: hold_release
    release_window: 10.0        # W [√(d/g)]
sweep:
  axes:
    - path: viscous_number      # κ = ν Δt/Δx² [1]
      values: [0.08333333333333333, 0.041666666666666664, 0.020833333333333332, 0.041666666666666664, 0.020833333333333332]
      group: step
    - path: sub_grid_viscous_number  # K [1]: τ = K Δx²/ν; null = τ = Δt
      values: [null, null, null, 0.08333333333333333, 0.08333333333333333]
      group: step
search:
  lower: 0.03                   # r = ΔP/(ρ_s g d) [1]
  upper: 0.15                   # [1]
  relative_tolerance: 0.02      # θ_c to 2 %
  criterion: held_moment
  method: interpolation
execution:
  jobs: 2
  timeout: 1800                 # [s] per case (the 1/48 runs take 4 times the main job's)
output:
  formats: [parquet, csv]
  time_series: false
