# A mission for `sitl-gcs mission upload docs/examples/square_mission.yaml`, then
# `sitl-gcs mission start` (it arms a vehicle on the ground; or in the air). Points: local NED [m]
# (north, east, down: -3 is 3 m up); the format: gcs_tools/mission_file.py.
- takeoff: 3                          # climb where it is to 3 m above home
- speed: 3                            # cruise at 3 m/s from here on
- waypoint: [5, 0, -3]
- waypoint: {ned: [5, 5, -3], hold_s: 1}
- waypoint: [0, 5, -4]
- loiter: 2                           # hold 2 s where it is
- rtl                                 # climb to RTL_RETURN_ALT, fly home, land
