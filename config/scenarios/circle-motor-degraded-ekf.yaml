# Beyond the paper (issue 19): circle-motor-degraded (see that file) flown on the EKF with realistic sensors (seed 3).
name: circle-motor-degraded-ekf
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
sensors: {base: realistic, seed: 3}
estimator: ekf
preroll_s: 5.0
events:
  - {t_s: 5.0, set: {SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.7}}
