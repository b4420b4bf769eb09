# Paper case 2(a), eq. (30): high-speed circle, r = 2 m, w = 5.25 rad/s (10.5 m/s),
# b_1d = [1, 0, 0]; x0 = [2, 0, 0], v0 = 0, R0 = I, omega0 = 0. Disturbance-free.
# Tether of eq. (27), l_t = 2 m, anchored at the origin (the circle's centre).
# Choices: the physical 'constraint' tether model (slack below l_t, tension >= 0; the paper's
# eq. (6) is selectable with model: paper). No drag (that is case 2b).
# Duration 15 s is not given by the paper: chosen to cover its figures (~0-15 s).
name: paper-2a
duration_s: 15.0
initial:
  position_ned: [2.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
  omega_frd: [0.0, 0.0, 0.0]
trajectory:
  type: circle
  radius_m: 2.0
  omega_rad_s: 5.25
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0                      # b_1d = [1, 0, 0]
environment:
  tether: {length_m: 2.0, model: constraint}
  wind_ned: [0.0, 0.0, 0.0]
  ground: false
actuator: motors
events: []
