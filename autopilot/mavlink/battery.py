"""The battery as MAVLink says it: the simulator's BATTERY_STATUS read into a
:class:`~autopilot.vehicle.failsafes.BatteryReport`, and the autopilot's own BATTERY_STATUS
(battery 0, component 1, where ground stations look for it) and SYS_STATUS battery fields.

The simulator (component 25) reports its battery at a few Hz of simulated time; the autopilot
does not forward that frame but reports the battery as its own, on its telemetry schedule (1 Hz
by default, SET_MESSAGE_INTERVAL 147 changes it), with the charge state of its own thresholds
(BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR). No report (yet, or for 5 s of autopilot time: a
simulator without a battery, SIM_BAT_ENABLE off, ``autopilot.core.BATTERY_STALE_S``): no
BATTERY_STATUS, and SYS_STATUS says "no battery" as before (voltage UINT16_MAX, current and
remaining -1).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.vehicle.failsafes import BatteryReport

MSGID_BATTERY_STATUS = mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS
_UINT16_UNKNOWN, _INT16_MAX = 65535, 32767
_NAN = float("nan")
CHARGE_STATES = (  # by the battery failsafe's level: ok, low, critical, emergency
    mavlink2.MAV_BATTERY_CHARGE_STATE_OK,
    mavlink2.MAV_BATTERY_CHARGE_STATE_LOW,
    mavlink2.MAV_BATTERY_CHARGE_STATE_CRITICAL,
    mavlink2.MAV_BATTERY_CHARGE_STATE_EMERGENCY,
)


def report_of(msg) -> BatteryReport:
    """A BATTERY_STATUS (any sender) as a report: the cells with a voltage (voltages 1-10 not
    UINT16_MAX, voltages_ext 11-14 not 0) are the pack; a lone first cell is the pack's total
    (MAVLink's rule for unknown cell voltages)."""
    cells = [v for v in msg.voltages if v != _UINT16_UNKNOWN] + [v for v in getattr(msg, "voltages_ext", ()) if v]
    volts = tuple(v * 1e-3 for v in cells)
    return BatteryReport(
        sum(volts) if volts else _NAN,
        _NAN if msg.current_battery == -1 else msg.current_battery * 1e-2,
        _NAN if msg.battery_remaining == -1 else msg.battery_remaining * 1e-2,
        max(msg.current_consumed, 0) * 1e-3,
        max(msg.energy_consumed, 0) * 100.0,
        volts if len(volts) > 1 else (),
        float(max(getattr(msg, "time_remaining", 0), 0)),
    )


def _clip(v: float, lo: int, hi: int, unknown: int) -> int:
    if not math.isfinite(v):
        return unknown
    return lo if v <= lo else hi if v >= hi else int(round(v))


def sys_status_fields(report: BatteryReport | None) -> tuple[int, int, int]:
    """SYS_STATUS voltage_battery [mV], current_battery [cA], battery_remaining [%]."""
    if report is None:
        return _UINT16_UNKNOWN, -1, -1
    return (
        _clip(report.voltage_v * 1000.0, 0, _UINT16_UNKNOWN - 1, _UINT16_UNKNOWN),
        _clip(report.current_a * 100.0, -1, _INT16_MAX, -1),
        _clip(report.remaining * 100.0, 0, 100, -1),
    )


def battery_status(e, s) -> tuple:
    """BATTERY_STATUS of the latest report (``s.battery``), charge state from ``s.battery_level``."""
    b = s.battery
    if b is None:
        return ()
    cells = [_clip(v * 1000.0, 0, _UINT16_UNKNOWN - 1, _UINT16_UNKNOWN) for v in b.cell_voltages_v]
    if not cells:  # the total in the first cell
        cells = [_clip(b.voltage_v * 1000.0, 0, _UINT16_UNKNOWN - 1, _UINT16_UNKNOWN)]
    voltages = (cells[:10] + [_UINT16_UNKNOWN] * 10)[:10]
    ext = (cells[10:14] + [0] * 4)[:4]
    _, current, remaining = sys_status_fields(b)
    return (
        e.message(e.mav.battery_status_encode(
            0, mavlink2.MAV_BATTERY_FUNCTION_ALL, mavlink2.MAV_BATTERY_TYPE_LIPO, _INT16_MAX, voltages, current,
            _clip(b.consumed_ah * 1000.0, 0, 2**31 - 1, -1), _clip(b.energy_j / 100.0, 0, 2**31 - 1, -1),
            remaining, _clip(b.time_left_s, 0, 2**31 - 1, 0), CHARGE_STATES[min(max(s.battery_level, 0), 3)], ext,
        )),
    )  # fmt: skip
