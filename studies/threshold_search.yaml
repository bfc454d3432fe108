# Threshold search: for two grains, bisect the pressure-drop ratio r = ΔP/(ρ_s g d) for the
# smallest value at which the particle rolls (C1) within 0.15 s of the forcing start.
# Each group: 2 + ceil(log2((2.0 − 0.3)/0.05)) = 8 runs; both groups run side by side.
#   mics-study run studies/threshold_search.yaml
name: threshold_search
study_type: threshold_search
description: Critical pressure-drop ratio by bisection for two specific gravities.
case:
  cells_per_diameter: 8
  time_step: 2.0e-4             # Δt [s]
  forcing_steps: 800            # 0.16 s ≥ the horizon
  settling:
    max_time: 0.3               # [s]
sweep:
  axes:
    - path: specific_gravity    # s [1]
      values: [2.5, 2.65]
search:
  lower: 0.3                    # [1]
  upper: 2.0                    # [1]
  tolerance: 0.05               # [1]
  horizon: 0.15                 # [s]
execution:
  jobs: 2
  timeout: 900                  # [s] per case
