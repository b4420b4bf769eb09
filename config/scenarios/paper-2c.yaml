# Paper case 2(c): case 2(a) (eq. (30), tether l_t = 2 m, no drag) with the mass raised from
# 4 kg to 6 kg at t = 5 s (the paper's text on Figure 9); the controller keeps assuming 4 kg.
# Choices: the inertia stays that of eq. (27) (the paper says nothing about it); the physical
# 'constraint' tether model (eq. (6) is selectable with model: paper).
# Duration 15 s is not given by the paper: chosen to cover its figures (~0-15 s).
name: paper-2c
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
events:
  - {t_s: 5.0, mass_kg: 6.0}
