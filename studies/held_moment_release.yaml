# Does the held-moment threshold predict what a released grain does? (docs/validation.md §9.2)
#
# The main job's first grain (d = 1 cm, s = 2.5, ν = 1e-3 m²/s, 8 cells per d) at ratios r just below and above
# the root of its held moment balance (r_c = 0.0576 at 8 cells per d: the main job, studies/threshold.yaml), held
# until the flow is steady and then watched for a long window, W = 150 √(d/g). The held-moment criterion says the
# grain stays below r_c and leaves, ever more slowly as r → r_c⁺, above it.
#   mics-study run studies/held_moment_release.yaml     (5 runs, ≈ 3 min on 2 cores)
name: held_moment_release
description: Released grains just below and above the held-moment threshold, W = 150 √(d/g).
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  forcing:
    protocol: hold_release
    release_window: 150.0       # W [√(d/g)]
sweep:
  axes:
    - path: pressure_drop_ratio # r = ΔP/(ρ_s g d) [1]
      values: [0.054, 0.0565, 0.0585, 0.06, 0.0625]
execution:
  jobs: 2
  timeout: 1800                 # [s] per case
