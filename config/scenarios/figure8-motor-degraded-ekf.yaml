# Beyond the paper (issue 19, not tuned on): figure8 (see that file: the lemniscate of Gerono,
# a = 2 m, w = 0.5 rad/s, eq. (31) drag) flown on the EKF with realistic sensors (seed 3), with
# motor 1 (front) weakened to 70 % at t = 8 s, unannounced, as circle-motor-degraded does it. A
# scenario no parameter of paper-adaptive or of the estimator was chosen on: it checks that
# what holds on circle-motor-degraded-ekf is not a property of the circle.
name: figure8-motor-degraded-ekf
duration_s: 25.0
initial:
  position_ned: [0.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
trajectory:
  type: figure8
  amplitude_m: 2.0
  omega_rad_s: 0.5
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  drag: {mu1: 0.172, mu2: 0.0025}   # eq. (31)
  ground: false                     # starts airborne at z = 0
actuator: motors
sensors: {base: realistic, seed: 3}
estimator: ekf
preroll_s: 5.0
events:
  - {t_s: 8.0, set: {SIM_ENGINE_FAIL: 1, SIM_ENGINE_MUL: 0.7}}
