# Beyond the paper (issue 15): a circle the paper did not fly, to measure the radial offset that
# eq. (20) leaves without acceleration feed-forward and the sag of a mass change without a tether.
# Circle r = 2 m, w = 1 rad/s (2 m/s, centripetal 2 m/s^2), b_1d = [1, 0, 0]; x0 = [2, 0, 0] on the
# circle, at rest, level. No tether (the controller must make the centripetal acceleration itself).
# Eq. (31) drag (mu1 = 0.172 N s/m, mu2 = 0.0025 N s^2/m^2) on the airspeed v - wind, with a
# constant 2 m/s wind, wind_ned = [2, 0, 0]: the air moves towards the north (a wind from the south,
# as meteorologists name it). The issue's text says "from the north", but its table was measured
# with this sign: it reproduces it to the digit; [-2, 0, 0] gives path errors up to 4 % different. Mass 4 -> 6 kg at t = 5 s; the controller keeps assuming 4 kg (CTRL_MASS).
# Duration 15 s, as the paper's circles.
name: circle-wind-mass
duration_s: 15.0
initial:
  position_ned: [2.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
  omega_frd: [0.0, 0.0, 0.0]
trajectory:
  type: circle
  radius_m: 2.0
  omega_rad_s: 1.0
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0                      # b_1d = [1, 0, 0]
environment:
  drag: {mu1: 0.172, mu2: 0.0025}   # eq. (31)
  wind_ned: [2.0, 0.0, 0.0]         # [m/s]
  ground: false                     # starts airborne at z = 0
actuator: motors
events:
  - {t_s: 5.0, mass_kg: 6.0}
