# A user's own scene (case_type: scene): two free discs and a fixed obstacle in a closed no-slip box whose
# lid starts moving at t = 0.05 s (a driven cavity), with gravity; swept over the fluid's viscosity.
# Every quantity is SI; the keys are documented in `mics-study schema` and README "Your own scene".
#   mics-study run studies/scene.yaml && mics-study report runs/scene
name: scene
case_type: scene
description: Two settling discs and a fixed obstacle in a lid-driven box.
case:
  length: 0.02                  # box along x [m]
  height: 0.02                  # box along y [m]
  cells_x: 64                   # [1]
  cells_y: 64                   # [1]
  sides:
    x_low: {kind: no_slip}
    x_high: {kind: no_slip}
    y_low: {kind: no_slip}
    y_high: {kind: no_slip}     # the lid; its speed is scheduled below
  fluid:
    density: 1000.0             # ρ_f [kg/m³]
    kinematic_viscosity: 1.0e-5 # ν [m²/s]
    gravity: [0.0, -9.81]       # [m/s²]
  discs:
    - {position: [0.007, 0.014], diameter: 0.0025, density: 1250.0}              # free
    - {position: [0.013, 0.015], diameter: 0.0025, density: 1100.0}              # free
    - {position: [0.010, 0.006], diameter: 0.003, density: 2500.0, motion: fixed} # an obstacle
  forcing:
    wall_velocity:
      y_high: {profile: step, value: 0.02, start: 0.05}   # lid speed [m/s] from t = 0.05 s
  time_step: 2.0e-4             # Δt [s] (ν Δt/Δx² = 0.02 and 0.04; the run checks Courant every step)
  duration: 0.3                 # [s]
  record_interval: 5            # time-series row every 5 steps
sweep:
  axes:
    - path: fluid.kinematic_viscosity   # ν [m²/s]
      values: [1.0e-5, 2.0e-5]
execution:
  jobs: 2
  timeout: 900
