# Oscillatory forcing (docs/method.md §8d): ΔP = ρ_s g d [r + a sin(2π t/T)] from the settled state, a wave-like
# forcing about a mean r = 0.03 (below the steady threshold of this grain). The search bisects the amplitude a for
# each period T = 10, 20, 40 √(d/g): the grain "moves" when C1 happens within the horizon of 1.9 s (60 √(d/g): 6,
# 3 and 1.5 periods, including the flow's spin-up from rest). Grain as studies/threshold_window.yaml. (At T = 5 the
# grain did not move even at a = 0.3 — crest r = 0.33 — within 12 periods: the viscous flow cannot follow so fast a
# wave; that period is left out so that every group is bracketed.)
#   mics-study run studies/threshold_waves_horizon.yaml       (3 groups × ≈ 8 runs, ≈ 15 min on 2 cores)
name: threshold_waves_horizon
study_type: threshold_search
description: Critical wave amplitude of the oscillatory protocol against the period.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  pressure_drop_ratio: 0.03     # mean r [1]
  forcing_steps: 15000          # ≥ the horizon [1]
  forcing:
    protocol: oscillatory
sweep:
  axes:
    - path: forcing.oscillation_period   # T [√(d/g)]
      values: [10.0, 20.0, 40.0]
search:
  parameter: forcing.oscillation_amplitude
  lower: 0.01
  upper: 0.3
  relative_tolerance: 0.05
  horizon: 1.9                  # [s]
execution:
  jobs: 2
  timeout: 1800
