# The quadrotor of the paper, eq. (27): m, d, l_t, c_T, c_M, J as printed.
# Every other value is not given by the paper; each one says what was chosen and why.
# Frames: body FRD; motor numbering, azimuths and spins as in sitl_common/airframe.py.
# Read by sitl_common.vehicle_config.load_vehicle (unknown keys are rejected).

name: paper_quad

mass_kg: 4.0                     # eq. (27)
inertia_kg_m2:                   # eq. (27), body FRD about the centre of mass
  - [0.0820, 0.0, 0.0]
  - [0.0, 0.0820, 0.0]
  - [0.0, 0.0, 0.1490]
# Not in the paper: standard gravity, as in ref. [20] (Lee, Leok & McClamroch 2010).
gravity_m_s2: 9.81
arm_length_m: 0.3150             # eq. (27): d
thrust_coefficient_n_per_rad2_s2: 1.3234e-5    # eq. (27): c_T, thrust per rotor = c_T w^2
moment_coefficient_nm_per_rad2_s2: 1.0697e-7   # eq. (27): c_M, drag torque per rotor = c_M w^2

motors:
  # '+' frame of eq. (7): 1 front, 2 right, 3 back, 4 left (azimuth from body x towards body y).
  azimuth_deg: [0.0, 90.0, 180.0, 270.0]
  # Seen from above. Eq. (7)'s yaw row is [c_M, -c_M, c_M, -c_M]; with this numbering that is
  # motors 1 and 3 counter-clockwise, 2 and 4 clockwise (sitl_common/airframe.py explains why).
  spin: [ccw, cw, ccw, cw]
  # Not in the paper. Hover needs ~861 rad/s at 4 kg and ~1055 rad/s at 6 kg (case 2c); the
  # high-speed case peaked ~1650 rad/s in a numerical study (paper-notes). 1750 rad/s gives a
  # thrust/weight ratio of ~4.1 at 4 kg: high-performance but real. Not tuned to any figure. In
  # this project's runs the paper law peaks at 1482 rad/s in cases 2a/2c and saturates (1750)
  # while righting in case 3.
  max_speed_rad_s: 1750.0
  # Not in the paper: rotors cannot reverse and eq. (7) has only w^2, so the floor is 0.
  min_speed_rad_s: 0.0
  # Not in the paper: 0 = ideal (speed follows the command at once), because the paper's
  # model, eq. (7), has no motor dynamics. Set > 0 for a first-order lag.
  time_constant_s: 0.0

drag:
  # Eq. (31), the drag model of eq. (4). Whether a run uses drag is the scenario's choice.
  mu1_n_s_per_m: 0.172
  mu2_n_s2_per_m2: 0.0025

tether:
  length_m: 2.0                  # eq. (27): l_t; whether a run uses it is the scenario's choice
