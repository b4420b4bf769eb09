"""The commands the simulator component answers itself (both processes and the ground tools
use these numbers): a broadcast of one is left to the simulator by the autopilot."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as _dialect

# MAV_CMD_USER_1, this project's "schedule a SIM_* change at simulated time T": param1 = index
# of the SIM_* parameter (table order), param2 = value, param3 = T [s] (NaN = now).
MAV_CMD_SCHEDULE_SIM_CHANGE = 31010
MAV_CMD_DO_PAUSE_CONTINUE = _dialect.MAV_CMD_DO_PAUSE_CONTINUE  # param1 0 = pause, 1 = continue
SIM_COMMANDS = frozenset((MAV_CMD_DO_PAUSE_CONTINUE, MAV_CMD_SCHEDULE_SIM_CHANGE))
