# Beyond the paper (issue 20): the untethered 2 m/s circle (r = 2 m, w = 1 rad/s) at 5 m
# (z_ned = -5), from rest at x0 = [2, 0, -5], motor 1 (front) lost mid-circle at t = 6 s,
# unannounced (SIM_ENGINE_FAIL 1, SIM_ENGINE_MUL 0). The rotor-loss physics as in
# hover-rotor-loss-1 (docs/rotor-loss.md): yaw damping 0.01707 N m s/rad, rotor inertia 8.0e-5 kg
# m^2, rotor lag 0.03 s. The override keeps flying the circle the mode gives. Duration 20 s.
name: circle-rotor-loss
duration_s: 20.0
initial:
  position_ned: [2.0, 0.0, -5.0]
trajectory:
  type: circle
  radius_m: 2.0
  omega_rad_s: 1.0
  center_ned: [0.0, 0.0, -5.0]
  yaw_rad: 0.0
environment:
  ground: false
  wind_ned: [0.0, 0.0, 0.0]      # still air (the rotor-loss sweep sets 2 m/s north)
actuator: motors
events:
  - {t_s: 0.0, set: {SIM_ROT_DAMP_Z: 0.01707, SIM_ROTOR_J: 8.0e-5, SIM_MOTOR_TAU: 0.03}}
  - {t_s: 6.0, set: {SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.0}}
