# Beyond the paper (issue 26): a three-dimensional Lissajous curve, frequencies 2 : 3 : 1,
# x_d(t) = [2 sin(0.6 t), 2 sin(0.9 t), 0.5 sin(0.3 t)] m: it closes after 2 pi / 0.3 = 20.9 s.
# Its speed never drops to 0 (the three cosines of the velocity never vanish together; a phase of
# pi/2 on north would make them, at t = 5.24 s, where the curve stops and retraces itself: the
# first version of this file had it, and was changed after its first run).
# Speed up to 2.2 m/s (at the start), acceleration up to 1.8 m/s^2, and the height moves by
# +-0.5 m (the only scenario here where z_d is not constant). Starts on the curve, at the origin,
# at rest, level (x_d starts at [1.2, 1.8, 0.15] m/s). Eq. (31) drag, no wind, no tether.
name: lissajous
duration_s: 21.0
initial:
  position_ned: [0.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
trajectory:
  type: lissajous
  amplitude_ned: [2.0, 2.0, 0.5]
  omega_ned: [0.6, 0.9, 0.3]
  phase_ned: [0.0, 0.0, 0.0]
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0
environment:
  drag: {mu1: 0.172, mu2: 0.0025}   # eq. (31)
  ground: false
actuator: motors
events: []
