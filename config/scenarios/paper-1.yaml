# Paper case 1, eq. (29): low-speed circle, r = 2 m, w = pi/4 rad/s (1.57 m/s), b_1d = [1, 0, 0].
# x0 = [2, 0, 0] (on the circle at t = 0), v0 = 0, R0 = I, omega0 = 0.
# On the tether of eq. (27), l_t = 2 m, anchored at the origin (the circle's centre), as the paper
# flew it: its simulation section is of a tethered quadrotor throughout (abstract, Section 4 and
# the conclusion: "the simulation is conducted by the tethered quadrotor"), its vehicle parameters
# eq. (27) include l_t = 2 m, and case 1's circle has radius 2 m = l_t with x0 = [2, 0, 0] on the
# tether's sphere. The tether then holds the radius and carries the centripetal force
# m (r w)^2 / l_t (4.9 N), which eq. (20) (no acceleration feed-forward) does not command.
# The untethered reading is paper-1-free.yaml.
# Choices: the physical 'constraint' tether model (slack below l_t, tension >= 0; the paper's
# eq. (6) is selectable with model: paper). No drag (the paper uses it only in case 2b).
# Duration 15 s is not given by the paper: chosen to cover its figures (~0-15 s).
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
  tether: {length_m: 2.0, model: constraint}
  wind_ned: [0.0, 0.0, 0.0]
  ground: false                     # starts airborne at z = 0
actuator: motors
events: []
