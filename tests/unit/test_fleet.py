"""``sitl-gcs fleet`` without starting anything: PX4's instance ports with the ground-station
port shared, homes spaced on the map, the fleet size checked, the status lines (rewritten in
place on a terminal). Plans on real ports: tests/process/test_fleet_plan.py."""

from __future__ import annotations

import io
from types import SimpleNamespace

import pytest

from gcs_tools.commands import fleet as fleet_cmd
from gcs_tools.fleet import Fleet, FleetMonitor, Vehicle, home_of, instance_ports
from gcs_tools.link import mavlink2
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane
from sitl_common.px4 import HOLD_MODE


def test_instance_ports_follow_px4_and_share_the_ground_station_port():
    p = instance_ports(3)
    assert (p.sim, p.gcs_local, p.api, p.api_local, p.gcs) == (4563, 18573, 14543, 14583, 14550)


def test_homes_stand_spacing_apart_to_the_east():
    ltp = LocalTangentPlane.at(DEFAULT_HOME)
    n, e, d = ltp.to_ned(*home_of(2, 3.0))
    assert abs(n) < 1e-6 and abs(e - 6.0) < 1e-6 and abs(d) < 1e-6
    assert home_of(0, 3.0) == pytest.approx(DEFAULT_HOME)


@pytest.mark.parametrize("n", [0, -1, 65, 1.5])
def test_fleet_size_is_checked(tmp_path, n):
    with pytest.raises(ValueError, match="fleet size"):
        Fleet(n, tmp_path)


class _FakeLink:
    def __init__(self, system, msgs):
        self.system_id, self.msgs = system, msgs
        self.autopilot = (system, 1)

    def get(self, t, c=None):
        return self.msgs.get(t)


def _monitor(msgs_by_vehicle, now=100.0):
    m = FleetMonitor.__new__(FleetMonitor)  # no sockets: the lines only
    m.clock = lambda: now
    m.started = now - 4.0
    m.vehicles = [Vehicle(i, i + 1, instance_ports(i), None) for i in range(len(msgs_by_vehicle))]
    m.links = [_FakeLink(i + 1, msgs) for i, msgs in enumerate(msgs_by_vehicle)]
    m.heard_s = {1: now - 0.5, 2: now - 5.0}
    return m


def test_status_lines_name_mode_armed_position_battery_and_link():
    hb = SimpleNamespace(base_mode=mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, custom_mode=HOLD_MODE)
    lp = SimpleNamespace(x=1.0, y=-2.0, z=-3.0)
    st = SimpleNamespace(battery_remaining=87)
    m = _monitor([{"HEARTBEAT": hb, "LOCAL_POSITION_NED": lp, "SYS_STATUS": st}, {"HEARTBEAT": hb}, {}])
    lines = m.lines({3: "sitl-sim exited with status 2"})
    assert lines[0].startswith("sys   1 (i0)  HOLD") and "ARMED" in lines[0]
    assert "x [  +1.00   -2.00   -3.00] m" in lines[0] and "bat  87 %" in lines[0] and lines[0].endswith("link ok")
    assert "x -" in lines[1] and "link LOST 5 s" in lines[1]
    assert lines[2] == "sys   3 (i2)  STOPPED: sitl-sim exited with status 2"
    assert _monitor([{}]).lines()[0] == "sys   1 (i0)  starting (4 s)"


def test_on_a_terminal_the_block_is_rewritten_in_place():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    m = _monitor([{}, {}])
    m.pump = lambda s: None
    now = [0.0]

    def clock():  # the monitor's clock, which _show reads: 50 ms further at each reading
        now[0] += 0.05
        return now[0]

    m.clock = clock
    out = Tty()
    fleet_cmd._show(m, SimpleNamespace(exited=dict), SimpleNamespace(refresh=10.0, duration=1.0), out)
    text = out.getvalue()
    assert text.count("\x1b[2Ksys   1") == text.count("\x1b[2Ksys   2") >= 2
    assert text.count("\x1b[2F") == text.count("\x1b[2Ksys   1") - 1  # back up over the 2 lines each time
