# Beyond the paper (issue 26): a figure-eight, the lemniscate of Gerono
# x_d(t) = a [sin wt, sin wt cos wt, 0], a = 2 m, w = 0.5 rad/s: one loop in 12.6 s, flown twice.
# Top speed sqrt(2) a w = 1.41 m/s at the crossing (where it starts), acceleration up to ~1.0 m/s^2,
# a curvature that changes sign twice a loop (what a circle never asks of the controller).
# The vehicle starts at the crossing point at rest, level, so every controller starts 1.41 m/s
# behind the schedule's speed, as on the paper's circles. Eq. (31) drag, no wind, no tether.
name: figure8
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
events: []
