# Beyond the paper (issue 19, not tuned on): hover-com-offset (see that file: hold at 3 m, the
# centre of mass 3 cm forward, the controllers not told) flown on the EKF with realistic sensors,
# seed 7 (a seed none of the other -ekf scenarios uses). No parameter was chosen on it.
name: hover-com-offset-ekf
duration_s: 10.0
initial:
  position_ned: [0.0, 0.0, -3.0]
trajectory:
  type: hold
  position_ned: [0.0, 0.0, -3.0]
  yaw_rad: 0.0
environment:
  ground: false
  com_offset_frd: [0.03, 0.0, 0.0]
actuator: motors
sensors: {base: realistic, seed: 7}
estimator: ekf
preroll_s: 5.0
