# Beyond the paper (issue 11): the paper's low-speed circle without the tether (paper-1-free:
# r = 2 m, w = pi/4 rad/s, b_1d = [1, 0, 0], from rest at x0 = [2, 0, 0]) with motor 1 (front,
# counter-clockwise) degraded to 70 % of its thrust and drag torque at t = 5 s, as ArduPilot's
# SIM_ENGINE_FAIL = 1 (bit 0 = motor 1), SIM_ENGINE_MUL = 0.7 would do it. The controllers are not
# told: their allocation still assumes four equal rotors. Duration 15 s, as the paper's circles.
name: circle-motor-degraded
duration_s: 15.0
initial:
  position_ned: [2.0, 0.0, 0.0]
trajectory:
  type: circle
  radius_m: 2.0
  omega_rad_s: 0.7853981633974483   # pi/4
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  ground: false                     # starts airborne at z = 0
actuator: motors
events:
  - {t_s: 5.0, set: {SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.7}}
