# Smoke study: three short runs of the paper's case (under a minute on 2 cores).
#   mics-study run studies/quick.yaml && mics-study report runs/quick
name: quick
description: Smoke test — the paper's case at three pressure-drop ratios, few steps.
case:
  particle_diameter: 0.01       # d [m]
  specific_gravity: 2.5         # s [1]
  cells_per_diameter: 8         # d/Δx (48 × 40 cells)
  time_step: 2.0e-4             # Δt [s]
  forcing_steps: 200            # 0.04 s of forcing
  settling:
    max_time: 0.3               # [s]
sweep:
  axes:
    - path: pressure_drop_ratio # r = ΔP/(ρ_s g d) [1]
      values: [0.8, 1.02, 1.3]
execution:
  jobs: 2
  timeout: 300                  # [s] per case
output:
  formats: [parquet, csv]
