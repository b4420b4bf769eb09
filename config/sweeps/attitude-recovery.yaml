# Region of attraction over the initial attitude (beyond the paper: case 3 flips from one 178 deg
# start). Hover at the origin (paper-3: hold x_d = 0, b_1d = north, at rest, no ground) from every
# tilt 0-180 deg (a roll, after a heading yaw 0-180 deg: ZYX Euler angles, see gcs_tools/sweep/keys.py),
# with rotors (paper-3: thrust >= 0) and with the idealised actuator (paper-3-ideal: negative
# collective thrust allowed). Success: recovered and holding, i.e. over the last 2 s of the 10 s
# run the mean position error is below 5 cm and the mean attitude error below 0.05 rad.
# 13 tilts x 5 headings x 2 actuators x 3 controllers = 390 runs, about a minute on 2 workers of an
# idle machine here (0.2 s per run; several minutes when the machine is shared).
name: attitude-recovery
scenarios: [paper-3, paper-3-ideal]
controllers: [paper, lee, pid]
grid:
  initial.attitude.roll_deg: [0, 15, 30, 45, 60, 75, 90, 105, 120, 135, 150, 165, 180]
  initial.attitude.yaw_deg: [0, 45, 90, 135, 180]
seed: 1
success:
  diverged: false
  track_err_final_m: {lt: 0.05}
  att_err_final_rad: {lt: 0.05}
summary:
  heatmap: success
  cdf: [path_err_final_m, pos_err_peak_m]
  metrics: [pos_err_peak_m, z_below_max_m, att_err_settle_s, pos_settle_s, track_err_final_m]
