# Beyond the paper (issue 20): hover at 5 m (z_ned = -5), motor 3 lost at t = 3 s, unannounced (SIM_ENGINE_FAIL bit
# 2, SIM_ENGINE_MUL 0: no thrust, no drag torque, as ArduPilot's SIM_ENGINE_FAIL does it;
# nothing is said to the autopilot, which must find it from the data). The rotor-loss physics is
# on from t = 0 (docs/rotor-loss.md derives each value): yaw damping mu1 d^2 = 0.172 x 0.315^2 =
# 0.01707 N m s/rad (eq. (31)'s linear drag at each hub), no roll/pitch damping (none sourced;
# 0 helps no controller), rotor inertia 8.0e-5 kg m^2 (a 10-inch propeller and motor bell), rotor
# lag 0.03 s. No ground (airborne start, as every scenario); the hold point is the setpoint. 15 s.
name: hover-rotor-loss-3
duration_s: 15.0
initial:
  position_ned: [0.0, 0.0, -5.0]
trajectory:
  type: hold
  position_ned: [0.0, 0.0, -5.0]
  yaw_rad: 0.0
environment:
  ground: false
  wind_ned: [0.0, 0.0, 0.0]      # still air (the rotor-loss sweep sets 2 m/s north)
actuator: motors
events:
  - {t_s: 0.0, set: {SIM_ROT_DAMP_Z: 0.01707, SIM_ROTOR_J: 8.0e-5, SIM_MOTOR_TAU: 0.03}}
  - {t_s: 3.0, set: {SIM_ENGINE_FAIL: 4, SIM_ENGINE_MUL: 0.0}}
