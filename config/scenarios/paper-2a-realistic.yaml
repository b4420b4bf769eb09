# Beyond the paper (issue 11): the paper's case 2(a) (paper-2a: high-speed circle, r = 2 m,
# w = 5.25 rad/s (10.5 m/s), b_1d = [1, 0, 0], from rest at x0 = [2, 0, 0], tether l_t = 2 m,
# 'constraint' model) flown on the autopilot's EKF (EST_TYPE 1) with the `realistic` sensor set
# (docs/scenarios.md, "Sensors": BMI088 IMU, MS5611 baro, compass, u-blox M8 GPS at 10 Hz behind
# 100 ms). The ground tools set the EKF's EST_* from these sensors (gcs_tools/estimator_match.py).
# Before t = 0 the vehicle is held at x0 for preroll_s = 5 s (sensors running, disarmed) so the
# estimator converges; arming is at the end of it and the scenario's clock starts there.
name: paper-2a-realistic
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
  yaw_rad: 0.0
environment:
  tether: {length_m: 2.0, model: constraint}
  wind_ned: [0.0, 0.0, 0.0]
  ground: false
actuator: motors
sensors: {base: realistic, seed: 1}
estimator: ekf
preroll_s: 5.0
events: []
