# Paper case 3, eq. (32), with the IDEALISED actuator: the plant applies the commanded
# (f, tau) directly, negative collective thrust allowed. No real rotor can do that (eq. (7)
# gives f >= 0); this variant exists to compare with the paper's Figures 10-11, and results
# from it must be labelled as idealised. Everything else is identical to paper-3.yaml:
# hold x_d = [0, 0, 0], b_1d = [1, 0, 0]; x0 = 0, v0 = 0, omega0 = 0; R0 as printed (~178 deg
# about x); no tether (eq. (6) divides by |x| = 0 there); no drag.
# Duration 10 s is not given by the paper: chosen to cover its figures and the settling.
name: paper-3-ideal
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
  ground: false
actuator: ideal-wrench              # idealised: commanded (f, tau) applied directly
events: []
