"""The runners: one scenario flown on the real autopilot and simulator, and what that means.

- :mod:`gcs_tools.runners.plan`: the scenario plan both runners carry out (x_d(t) and its upload,
  the autopilot parameters, the simulator's SIM_* environment and event schedule);
- :mod:`gcs_tools.runners.inprocess`: both in this process, joined by an in-memory HIL link
  (:func:`~gcs_tools.runners.inprocess.run_scenario`);
- :mod:`gcs_tools.runners.mavlink`: ``sitl-sim`` + ``sitl-autopilot`` over MAVLink, started here
  or attached to (:func:`~gcs_tools.runners.mavlink.run_one`).

The command line (:mod:`gcs_tools.commands`, :mod:`gcs_tools.cli`) and the sweeps
(:mod:`gcs_tools.sweep`) import the runners; the runners import neither (import-linter).
"""
