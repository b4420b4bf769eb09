# The tutorial's sweep (docs/plugins.md): the template plugin my-pd against paper-adaptive, lee
# and pid in the hover of config/scenarios/hover-turbulence.yaml (Dryden turbulence, a gust at
# 8 s), shortened to 10 s, with the plugin's position gain MYPD_KP swept (a MAVLink parameter it
# declares, so a sweep key `params.MYPD_KP`). 2 gains x 4 controllers = 8 runs.
name: my-pd-vs-baselines
scenarios: [hover-turbulence]
controllers: [my-pd, paper-adaptive, lee, pid]
set:
  duration_s: 10.0
grid:
  params.MYPD_KP: [2.0, 4.0]
seed: 1
success: {diverged: false, track_err_final_m: {lt: 0.3}}
summary:
  heatmap: track_err_final_m
  cdf: [track_err_final_m]
  metrics: [track_err_final_m, pos_err_peak_m, tilt_max_deg]
