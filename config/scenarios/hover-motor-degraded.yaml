# Beyond the paper (issue 19): hold at 3 m (z_ned = -3), no tether, no drag, motor 1 (front,
# counter-clockwise) weakened to 60 % of its thrust and drag torque at t = 2 s, unannounced, as
# ArduPilot's SIM_ENGINE_FAIL = 1, SIM_ENGINE_MUL = 0.6 does it. A weak motor is a constant body
# torque (-(1 - 0.6) c_T w^2 d about body y, pitching the nose down) and a thrust loss; the
# controllers are not told. The issue's other rows (80, 50, 40 %) are the same file with another
# SIM_ENGINE_MUL (the when2fail sweep, config/sweeps/when2fail.yaml, ramps it). Duration 10 s.
name: hover-motor-degraded
duration_s: 10.0
initial:
  position_ned: [0.0, 0.0, -3.0]
trajectory:
  type: hold
  position_ned: [0.0, 0.0, -3.0]
  yaw_rad: 0.0
environment:
  ground: false
actuator: motors
events:
  - {t_s: 2.0, set: {SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.6}}
