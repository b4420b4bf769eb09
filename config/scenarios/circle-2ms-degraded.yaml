# Beyond the paper (issue 19): the 2 m/s untethered circle (r = 2 m, w = 1 rad/s, as
# circle-wind-mass without its wind and mass change), from rest at x0 = [2, 0, 0], with motor 1
# (front, counter-clockwise) weakened at t = 5 s, unannounced: SIM_ENGINE_FAIL = 1,
# SIM_ENGINE_MUL = 0.7 here; the when2fail sweep (config/sweeps/when2fail.yaml) ramps the
# multiplier and adds a centre-of-mass shift at the same time. Duration 15 s.
name: circle-2ms-degraded
duration_s: 15.0
initial:
  position_ned: [2.0, 0.0, 0.0]
trajectory:
  type: circle
  radius_m: 2.0
  omega_rad_s: 1.0
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  ground: false
actuator: motors
events:
  - {t_s: 5.0, set: {SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.7}}
