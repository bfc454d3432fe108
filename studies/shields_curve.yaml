# The critical-Shields curve of the 2-D disc pocket (docs/method.md §8d, §9.7): the hold_release θ_c of d = 1 cm,
# s = 2.5 discs in fluids of ν = 5e-3 … 1.5e-4 m²/s, i.e. D_gr = 0.84, 1.9, 3.9 and 8.7 (a decade), 8 cells per d,
# with the main job's criterion (held_moment: the held grain's steady moment balance, no release window) and its
# interpolating search. The release is kept short (1 √(d/g)): the criterion does not use it.
# mics-study report draws θ_c(D_gr) with Soulsby–Whitehouse and the static pivoting-grain model.
# courant_number 0.02: the laminar flow of the least viscous fluid reaches ≈ 1.6 m/s at the lid.
#   mics-study run studies/shields_curve.yaml && mics-study report runs/shields_curve   (≈ 7–10 min on 2 cores; 7 min 17 s measured, docs/validation.md §9.6)
name: shields_curve
study_type: threshold_search
description: Horizon-free critical Shields number against the dimensionless grain size.
case:
  wall_shear: cell              # the model of this study's tables in docs/validation.md, run before the default became continuous
  pressure:
    target_fraction: 0          # the pressure solve of this study's tables, run before each solve was asked for 0.25 D₀
  time_step: null               # [s]
  courant_number: 0.02          # [1]
  forcing:
    protocol: hold_release
    max_hold_time: 600.0        # [√(d/g)]
    release_window: 1.0         # W [√(d/g)]: not used by the criterion
sweep:
  axes:
    - path: kinematic_viscosity # ν [m²/s]
      values: [5.0e-3, 1.5e-3, 5.0e-4, 1.5e-4]
search:
  lower: 0.02                   # r = ΔP/(ρ_s g d) [1]
  upper: 0.4
  relative_tolerance: 0.02      # θ_c to 2 %
  criterion: held_moment
  method: interpolation
execution:
  jobs: 2
  timeout: 3600
