# Paper case 3, eq. (32): recovery from upside down (the flip example of ref. [20]).
# Hold x_d = [0, 0, 0], b_1d = [1, 0, 0]; x0 = 0, v0 = 0, omega0 = 0; R0 as printed (4 digits),
# a rotation of ~178 deg about body x; the loader re-orthonormalises it.
# Choices: no tether (eq. (6) divides by |x| = 0 at the start point, and the paper uses the
# tether only in case 2); no drag; real motors (rotor thrust >= 0, eq. (7)), so the vehicle
# falls while it rights itself; paper-3-ideal.yaml is the same run with the idealised actuator.
# Duration 10 s is not given by the paper: chosen to cover its figures and the settling.
name: paper-3
duration_s: 10.0
initial:
  position_ned: [0.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude:
    - [1.0, 0.0, 0.0]
    - [0.0, -0.9995, -0.0314]
    - [0.0, 0.0314, -0.9995]
  omega_frd: [0.0, 0.0, 0.0]
trajectory:
  type: hold
  position_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0                      # b_1d = [1, 0, 0]
environment:
  wind_ned: [0.0, 0.0, 0.0]
  ground: false                     # starts airborne at z = 0; it may fall below it
actuator: motors
events: []
