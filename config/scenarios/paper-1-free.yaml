# Paper case 1, eq. (29), WITHOUT the tether: low-speed circle, r = 2 m, w = pi/4 rad/s
# (V = r w = 1.57 m/s), b_1d = [1, 0, 0]; x0 = [2, 0, 0], v0 = 0, R0 = I, omega0 = 0.
# Everything else is identical to paper-1.yaml, which flies case 1 on the 2 m tether as the paper
# did. Untethered the paper's law must make the centripetal acceleration itself, and eq. (20)
# has no acceleration feed-forward: the velocity loop makes it only from a standing radial error
# e, k_v k_p e = u^2 / (r + e) at speed u, i.e. e (r + e) = u^2 / (k_v k_p) (~0.35 m outside the
# circle for k_v = 1.5, k_p = PAP_KP = 2 1/s). On that larger radius the vehicle's angular rate is
# below w, and eq. (9)'s nearest-point reference converges to the path, not the schedule, so the
# lag behind x_d(t) keeps growing. No drag. Duration 15 s, as paper-1.
name: paper-1-free
duration_s: 15.0
initial:
  position_ned: [2.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
  omega_frd: [0.0, 0.0, 0.0]
trajectory:
  type: circle
  radius_m: 2.0
  omega_rad_s: 0.7853981633974483   # pi/4
  center_ned: [0.0, 0.0, 0.0]
  yaw_rad: 0.0                      # b_1d = [1, 0, 0]
environment:
  wind_ned: [0.0, 0.0, 0.0]
  ground: false                     # starts airborne at z = 0
actuator: motors
events: []
