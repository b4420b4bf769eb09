# The issue-19 EKF rows over sensor seeds (docs/results.md, issue 19, "The EKF rows"): each -ekf
# scenario with its realistic sensors re-seeded 1-12 (GPS, IMU, compass and barometer noise drawn
# anew; the same seed is the same noise for every controller), paper-adaptive, lee and pid. One
# run per seed is one sample of the estimate's error in the last 20 % of the run, which is what the
# truth's errors of these scenarios mostly measure; the table of results.md was flown one run at a
# time with the same substitution (sensors: {base: realistic, seed: N}). 5 x 12 x 3 = 180 runs in
# process. Success as the scenarios' targets are stated for the hover (path err final < 0.05 m).
name: ekf-seeds
scenarios: [hover-motor-degraded-ekf, circle-motor-degraded-ekf, hover-turbulence-ekf, figure8-motor-degraded-ekf, hover-com-offset-ekf]
controllers: [paper-adaptive, lee, pid]
grid:
  sensors.seed: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
success: {diverged: false, path_err_final_m: {lt: 0.05}}
summary:
  cdf: [path_err_final_m, est_pos_err_final_m]
  metrics: [path_err_final_m, track_err_final_m, est_pos_err_final_m, path_err_after_event_peak_m, z_err_after_event_peak_m]
