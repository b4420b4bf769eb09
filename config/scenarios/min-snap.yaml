# Beyond the paper (issue 26): a minimum-snap polynomial (degree 7 per segment, C6 at the interior
# waypoints) through a 4 m square that climbs 1 m on two of its sides, 4 s per side, at rest at
# both ends: the trajectory a planner would hand the controller. Speed up to 2.2 m/s, acceleration
# up to 1.3 m/s^2. From 16 s
# to the end (20 s) x_d rests on the last waypoint, the start: the last 20 % of the run measures
# how each controller comes to rest there. Starts on the first waypoint at rest, level.
# Eq. (31) drag, no wind, no tether.
name: min-snap
duration_s: 20.0
initial:
  position_ned: [0.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
trajectory:
  type: min_snap
  waypoints_ned: [[0.0, 0.0, 0.0], [4.0, 0.0, -1.0], [4.0, 4.0, 0.0], [0.0, 4.0, -1.0], [0.0, 0.0, 0.0]]
  waypoint_t_s: [0.0, 4.0, 8.0, 12.0, 16.0]
  yaw_rad: 0.0
environment:
  drag: {mu1: 0.172, mu2: 0.0025}   # eq. (31)
  ground: false
actuator: motors
events: []
