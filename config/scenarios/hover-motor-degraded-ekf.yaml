# Beyond the paper (issue 19): hover-motor-degraded (see that file) flown on the EKF with realistic sensors (seed 3).
name: hover-motor-degraded-ekf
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
sensors: {base: realistic, seed: 3}
estimator: ekf
preroll_s: 5.0
events:
  - {t_s: 2.0, set: {SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.6}}
