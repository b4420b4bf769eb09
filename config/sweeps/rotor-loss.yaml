# A lost rotor (issue 20): motor 1-4 lost, unannounced (SIM_ENGINE_FAIL bit k-1, SIM_ENGINE_MUL 0),
# at hover (hover-rotor-loss-1: hold at 5 m), on the 2 m/s circle (circle-rotor-loss) and on the
# 5 m/s circle (circle-rotor-loss-5ms), in still air and in a 2 m/s wind from the south (blowing
# north), 5 samples per cell: the failure time drawn in [3, 3.5] s (where on the circle, and what
# motion, the loss meets).
# The rotor-loss physics of those scenarios is on (docs/rotor-loss.md). The override flies the same
# law whatever the controller, so the sweep flies `paper` (the controller matters only for the
# 8 ms before detection). Survival is PX4's bar of its motor-failure test: height error below 4 m,
# distance to the path below 5 m from the failure on, not diverged (no ground in these scenarios:
# the touchdown speed is the landing test's, tests/unit/test_rotor_loss_landing.py).
# 3 x 4 x 2 x 5 = 120 runs, ~2 min on 2 workers.
name: rotor-loss
scenarios: [hover-rotor-loss-1, circle-rotor-loss, circle-rotor-loss-5ms]
controllers: [paper]
grid:
  events[1].set.SIM_ENGINE_FAIL: [1, 2, 4, 8]
  environment.wind_ned[0]: [0.0, 2.0]
random:
  events[1].t_s: {uniform: [3.0, 3.5]}
samples: 5
seed: 20
success: {diverged: false, z_err_peak_m: {lt: 4.0}, path_err_after_event_peak_m: {lt: 5.0}}
summary:
  heatmap: success
  cdf: [path_err_after_event_peak_m]
  metrics: [z_err_peak_m, z_below_max_m, path_err_after_event_peak_m, path_err_final_m, track_err_final_m]
