# Beyond the paper (issue 19): hold at 3 m (z_ned = -3), no tether, no drag, the centre of mass
# 3 cm ahead of the rotors' geometric centre (SIM_COM_OFS_X = 0.03, body FRD; the controllers are
# not told): at hover thrust a constant nose-down torque f r_x = 1.18 N m, 9 % of the rotors'
# largest pitch torque. From t = 0. Duration 10 s.
name: hover-com-offset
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
