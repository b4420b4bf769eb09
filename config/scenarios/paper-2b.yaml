# Paper case 2(b): case 2(a) (eq. (30), tether l_t = 2 m) plus the aerodynamic drag of eq. (4)
# with the coefficients of eq. (31), mu1 = 0.172 N s/m, mu2 = 0.0025 N s^2/m^2. No wind.
# Choices: the physical 'constraint' tether model (eq. (6) is selectable with model: paper).
# Duration 15 s is not given by the paper: chosen to cover its figures (~0-15 s).
name: paper-2b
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
  drag: {mu1: 0.172, mu2: 0.0025}   # eq. (31)
  tether: {length_m: 2.0, model: constraint}
  wind_ned: [0.0, 0.0, 0.0]
  ground: false
actuator: motors
events: []
