# When to fail (issue 19; the idea of AdaptiveQuadBench's --when2fail): how weak may motor 1 get,
# and how far may the centre of mass move, before each controller loses the path? Both arrive
# unannounced at the scenario's event (hover: 2 s; circle: 5 s): motor 1 (front) at an efficiency
# (SIM_ENGINE_MUL, thrust and drag torque) from 1.0 down to 0.3 in steps of 0.05, and the centre
# of mass shifted forward (SIM_COM_OFS_X, body FRD, towards motor 1: both pitch the nose down) by
# 0 to 5 cm. Scenarios: the hover at 3 m (hover-motor-degraded, 10 s) and the 2 m/s untethered
# circle (circle-2ms-degraded, r = 2 m, w = 1 rad/s, 15 s). Holds: not diverged and the distance to
# the path stays below 0.2 m from the event to the end. 15 x 6 x 2 x 4 = 720 runs, ~12 min on one
# worker here. The per-controller thresholds (lowest efficiency held at no offset, largest offset
# held at full efficiency): python -m gcs_tools.sweep.when2fail reports/sweeps/when2fail.
name: when2fail
scenarios: [hover-motor-degraded, circle-2ms-degraded]
controllers: [paper, paper-adaptive, lee, pid]
grid:
  events[0].set.SIM_ENGINE_MUL: [1.0, 0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.65, 0.6, 0.55, 0.5, 0.45, 0.4, 0.35, 0.3]
  events[0].set.SIM_COM_OFS_X: [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
success: {diverged: false, path_err_after_event_peak_m: {lt: 0.2}}
summary:
  heatmap: success
  cdf: [path_err_after_event_peak_m]
  metrics: [path_err_after_event_peak_m, path_err_final_m, z_err_after_event_peak_m, att_err_after_event_max_rad, tilt_max_deg]
