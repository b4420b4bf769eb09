# Beyond the paper (issue 26): a minimum-snap polynomial (degree 7 per segment, C6 at the interior
# waypoints) through three sides of a 4 m square that climbs 1 m on two of them, 4 s per side, at
# rest at both ends: the trajectory a planner would hand the controller. Speed up to 2.1 m/s,
# acceleration up to 1.4 m/s^2. From 12 s to the end (15 s) x_d rests on the last waypoint, which
# is not the start: the last 20 % of the run measures how each controller comes to rest there.
# Starts on the first waypoint at rest, level. Eq. (31) drag, no wind, no tether.
# (A first version closed the square back to the start: a vehicle that never moved then "held"
# the rest claim; the path was opened after that run, before any claim was changed.)
name: min-snap
duration_s: 15.0
initial:
  position_ned: [0.0, 0.0, 0.0]
  velocity_ned: [0.0, 0.0, 0.0]
  attitude: identity
trajectory:
  type: min_snap
  waypoints_ned: [[0.0, 0.0, 0.0], [4.0, 0.0, -1.0], [4.0, 4.0, 0.0], [0.0, 4.0, -1.0]]
  waypoint_t_s: [0.0, 4.0, 8.0, 12.0]
  yaw_rad: 0.0
environment:
  drag: {mu1: 0.172, mu2: 0.0025}   # eq. (31)
  ground: false
actuator: motors
events: []
