# Beyond the paper (issue 11): the paper's low-speed circle without the tether (paper-1-free:
# r = 2 m, w = pi/4 rad/s, b_1d = [1, 0, 0], from rest at x0 = [2, 0, 0]) flown on the EKF with the
# `realistic` sensors, and the GPS lost for 3 s: a PX4-style failure injection `gps off` at
# t = 6 s, `gps ok` at t = 9 s. Without fixes the EKF dead-reckons on the IMU (with the baro and
# the compass); the path error grows, and comes back when the fixes do. Pre-roll 5 s as
# paper-2a-realistic. Duration 15 s, as the paper's circles.
name: circle-gps-loss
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
  - {t_s: 6.0, failure: {unit: gps, type: off, instance: 1}}
  - {t_s: 9.0, failure: {unit: gps, type: ok, instance: 1}}
