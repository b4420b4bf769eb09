# Paper case 1, eq. (29): low-speed circle, r = 2 m, w = pi/4 rad/s (1.57 m/s), b_1d = [1, 0, 0].
# x0 = [2, 0, 0] (on the circle at t = 0), v0 = 0, R0 = I, omega0 = 0.
# Choices: no tether and no drag (the paper uses them only in case 2; at 1.57 m/s neither is
# needed). Duration 15 s is not given by the paper: chosen to cover its figures (~0-15 s).
name: paper-1
duration_s: 15.0
initial:
  position_ned: [2.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
  omega_frd: [0.0, 0.0, 0.0]
trajectory:
  type: circle
  radius_m: 2.0
  omega_rad_s: 0.7853981633974483   # pi/4
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0                      # b_1d = [1, 0, 0]
environment:
  wind_ned: [0.0, 0.0, 0.0]
  ground: false                     # starts airborne at z = 0
actuator: motors
events: []
