# Threshold study: the paper's incipient-motion case (Ushijima et al., docs/method.md §8) swept over the
# pressure-drop ratio, the grain (diameter and specific gravity, zipped as two grains) and the
# resolution (three values, for a Richardson/GCI estimate of the onset time).
# 4 ratios × 2 grains × 3 resolutions = 24 cases, sized for a few minutes on 2 cores. The ratios
# bracket the rolling threshold for the 0.4 s forcing horizon: at r = 0.15 the disc stays in its
# pocket for all 2000 steps, at r = 0.25 it rolls after ≈ 9 √(d/g). (The flow keeps accelerating
# under a constant ΔP, so the threshold depends on the horizon: studies/threshold_search.yaml finds
# r ≈ 0.41–0.43 for 0.15 s.)
#   mics-study run studies/paper_sweep.yaml && mics-study report runs/paper_sweep
name: paper_sweep
description: Onset of rolling against the forcing, grain and resolution.
case:
  time_step: 2.0e-4             # Δt [s] (paper)
  forcing_steps: 2000           # the paper's 2000 steps (0.4 s); runs stop after release (C2) + margin
  settling:
    max_time: 0.3               # [s]
sweep:
  mode: product
  axes:
    - path: pressure_drop_ratio # r = ΔP/(ρ_s g d) [1]; paper 1.02
      values: [0.15, 0.25, 0.5, 1.02]
    - path: particle_diameter   # d [m]
      values: [0.01, 0.008]
      group: grain
    - path: specific_gravity    # s [1]: gravel 2.5, quartz 2.65
      values: [2.5, 2.65]
      group: grain
    - path: cells_per_diameter  # d/Δx
      values: [8, 12, 16]
execution:
  jobs: 2
  backend: loky
  timeout: 900                  # [s] per case
  retries: 1                    # after a timeout or crash only
output:
  formats: [parquet, csv]
  time_series: true
