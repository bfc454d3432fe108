# Ramp protocol (docs/method.md §8d): ΔP rises from the settled state at the rate ṙ = dr/dt per √(d/g); the
# quasi-steady Shields number at onset, ΔP(t_C1) H/(L (ρ_s − ρ_f) g d), is extrapolated to zero rate (table ramp).
# Same grain as studies/threshold_window.yaml (ν = 1e-3 m²/s, D_gr = 2.45, 8 cells per d): the zero-rate value is
# compared there with the hold_release θ_c.
#   mics-study run studies/threshold_ramp.yaml          (4 cases, ≈ 4 min on 2 cores)
name: threshold_ramp
description: θ at onset under a ramped pressure drop, against the ramp rate.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  pressure_drop_ratio: 0.3      # the ramp's cap r_max [1]
  forcing_steps: 60000          # enough for the slowest ramp to reach onset [1]
  forcing:
    protocol: ramp
sweep:
  axes:
    - path: forcing.ramp_rate   # ṙ [1 per √(d/g)]
      values: [0.001, 0.002, 0.004, 0.008]
execution:
  jobs: 2
  timeout: 1800
