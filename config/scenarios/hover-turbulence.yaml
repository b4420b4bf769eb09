# Beyond the paper (issue 11): hover in Dryden turbulence. Hold at 2 m (z_ned = -2), no tether,
# eq. (31) drag (mu1 = 0.172 N s/m, mu2 = 0.0025 N s^2/m^2; the only way the air acts on the
# vehicle), a 3 m/s mean wind towards the north and Dryden turbulence of intensity 1.5 m/s per axis
# and length scale 10 m (moderate turbulence near the ground, MIL-F-8785C; convected at the
# airspeed, ~3 m/s here, so the wind's correlation time is ~3 s), seed 2. Duration 20 s.
name: hover-turbulence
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
events:
  - {t_s: 8.0, gust: {amplitude_ned: [0.0, 4.0, 0.0], duration_s: 2.0}}   # a 4 m/s 1-cosine gust from the west
