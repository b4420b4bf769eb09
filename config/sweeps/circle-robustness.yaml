# Robustness of the high-speed circle (beyond the paper: case 2 flies one mass change and one drag).
# paper-2b: r = 2 m at w = 5.25 rad/s (10.5 m/s) on the 2 m tether, eq. (4) drag. Swept: the true
# mass after a change at t = 5 s (4 kg = no change; the controllers keep assuming CTRL_MASS = 4 kg,
# so 5, 6, 7 kg are mass ratios 1.25, 1.5, 1.75), the linear drag mu1 (eq. (31)'s 0.172 N s/m, 5x and
# 14x it; mu2 stays 0.0025 N s^2/m^2), and a horizontal wind drawn per run, each component uniform in
# [-3, 3] m/s. Success: not diverged and on the path, mean path error < 0.2 m over the last 3 s.
# 4 masses x 3 drags x 5 winds x 3 controllers = 180 runs, about a minute on 2 workers of an idle
# machine here (0.3 s per run; several minutes when the machine is shared).
name: circle-robustness
scenarios: [paper-2b]
controllers: [paper, paper-adaptive, lee]
set:
  events: [{t_s: 5.0, mass_kg: 4.0}]
grid:
  events[0].mass_kg: [4.0, 5.0, 6.0, 7.0]
  environment.drag.mu1: [0.172, 0.86, 2.4]
random:
  environment.wind_ned[0]: {uniform: [-3, 3]}
  environment.wind_ned[1]: {uniform: [-3, 3]}
samples: 5
seed: 7
success: {diverged: false, path_err_final_m: {lt: 0.2}}
summary:
  heatmap: success
  cdf: [path_err_final_m]
  metrics: [path_err_final_m, speed_final_mps, z_err_after_event_peak_m, tilt_max_deg, track_err_final_m]
