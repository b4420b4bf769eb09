# Beyond the paper (issue 19): hover-turbulence (see that file) flown on the EKF with realistic sensors (seed 3).
name: hover-turbulence-ekf
duration_s: 20.0
initial:
  position_ned: [0.0, 0.0, -2.0]
trajectory:
  type: hold
  position_ned: [0.0, 0.0, -2.0]
  yaw_rad: 0.0
environment:
  drag: {mu1: 0.172, mu2: 0.0025}   # eq. (31)
  wind_ned: [3.0, 0.0, 0.0]         # [m/s], the air moves north
  turbulence: {intensity_m_s: 1.5, length_scale_m: 10.0, seed: 2}
  ground: false
actuator: motors
sensors: {base: realistic, seed: 3}
estimator: ekf
preroll_s: 5.0
events:
  - {t_s: 8.0, gust: {amplitude_ned: [0.0, 4.0, 0.0], duration_s: 2.0}}   # a 4 m/s 1-cosine gust from the west
