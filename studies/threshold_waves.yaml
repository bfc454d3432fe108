# Horizon-free critical wave amplitude (docs/method.md §8d): ΔP = ρ_s g d [r + a sin(2π t/T)] about a mean
# r = 0.03 (θ = 0.042, below the grain's steady threshold r_c = 0.0576, θ_c = 0.080: studies/threshold.yaml).
#
# Protocol hold_oscillatory: the grain settles in still water and is held where it settled while the wave drives
# the flow, until the flow and the held grain's moment balance repeat from one period to the next (domain momentum
# within 1 % of itself, D_m/|F_G| within 2e-4), then released at a period end and watched for W = 60 √(d/g)
# (long enough to pass the phase of the held D_m's peak, ≈ 0.32–0.37 T, for every T here).
# Criterion held_moment: the grain moves when the largest D_m of the held grain over a period is ≥ 0 (the upstream
# contact opens at the wave's worst phase, just after its crest) — no horizon, no count of waves. The search interpolates the root of the peak
# D_m(a) between the bracket ends (± 0.4 × 2 %). As T → ∞ the wave is quasi-steady and a_c → r_c − r = 0.0276.
# Grain as studies/threshold.yaml's first (d = 1 cm, s = 2.5, ν = 1e-3 m²/s: D_gr = 2.45), 8 cells per d.
# (studies/threshold_waves_horizon.yaml is the older, horizon-bound version: C1 within 60 √(d/g).)
#   mics-study run studies/threshold_waves.yaml          (5 groups × 4–7 runs, ≈ 18 min on 2 cores)
name: threshold_waves
study_type: threshold_search
description: Critical wave amplitude per period (hold_oscillatory, held-moment criterion), horizon-free.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  pressure_drop_ratio: 0.03     # mean r [1]
  forcing:
    protocol: hold_oscillatory
    release_window: 60.0        # W [√(d/g)]
    max_hold_time: 1000.0       # [√(d/g)]: the longest wave needs three periods of 160
sweep:
  axes:
    - path: forcing.oscillation_period   # T [√(d/g)]
      values: [10.0, 20.0, 40.0, 80.0, 160.0]
search:
  parameter: forcing.oscillation_amplitude
  lower: 0.005                  # a [1]
  upper: 0.3
  relative_tolerance: 0.02
  criterion: held_moment        # the largest D_m of the held grain over a period ≥ 0
  method: interpolation
execution:
  jobs: 2
  timeout: 1800                 # [s] per case
output:
  formats: [parquet, csv]
  time_series: true
