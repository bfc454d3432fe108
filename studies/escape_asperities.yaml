# The released grain's escape with and without contact asperities (docs/validation.md §7.5b).
#
# The main job's first grain (d = 1 cm, s = 2.5, ν = 1e-3 m²/s) held until the flow is steady at r = 0.3 and then
# released, at 6, 8, 12, 16 and 24 cells per d. With touching discs (asperity height 0, the default) the three discs
# of the pocket seal the pore under the grain, and the release time C2 grows with the resolution (the escape
# opens a gap that starts at zero width). With asperity heights of 0.025 d and 0.05 d the grain rests 0.05 d and
# 0.1 d clear of its supports and the pore is open.
# Measured (docs/validation.md §7.5b): C2 grows from 8 to 24 cells per d by 141 % / 56 % / 30 % for h = 0 /
# 0.025 d / 0.05 d; only h = 0.05 d is monotone on 12 / 16 / 24 (observed order 1.26).
#   mics-study run studies/escape_asperities.yaml     (15 runs, ≈ 45 min on 2 cores: 12 runs take 15 min, the three
#                                                      24-cell runs 13–24 min each)
name: escape_asperities
description: Release time of a held-then-released grain at r = 0.3, with touching discs and with asperities of 0.025 d and 0.05 d.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # [s]
  kinematic_viscosity: 1.0e-3   # ν [m²/s]
  pressure_drop_ratio: 0.3      # r = ΔP/(ρ_s g d) [1]
  forcing:
    protocol: hold_release
    release_window: 20.0        # W [√(d/g)]
sweep:
  axes:
    - path: cells_per_diameter  # d/Δx [1]
      values: [6, 8, 12, 16, 24]
    - path: contact.asperity_height  # h [m]
      values: [0.0, 0.00025, 0.0005]
execution:
  jobs: 2
  timeout: 3600                 # [s] per case
