"""How ``sitl-gcs`` finds its vehicle by heartbeat (``open_autopilot``, ``--sysid``), against
scripted fake vehicles on 127.0.0.1 (per-test ports); and the ports and system id that ``-i N``
gives both processes.

Criteria: one vehicle is taken without --sysid and talked to as its own system; two on a
listening port are an error naming both with their addresses; --sysid picks one (commands go to
its system) and a --sysid nobody has is an error naming who was heard; ground stations,
simulators and a stranger claiming 40 system ids are never taken for the vehicle and cannot grow
the table; bad --sysid values are usage errors. ``-i 2`` makes both processes system 3 on their
base port + 2, with the ground-station port not offset.
"""

from __future__ import annotations

import io
import os
import re
import socket
import sys
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools.cli import main  # noqa: E402
from gcs_tools.link import LinkError, open_autopilot  # noqa: E402
from gcs_tools.link.tables import MAX_VEHICLES  # noqa: E402
from gcs_tools.processes import REPO_ROOT, ChildProcess, free_udp_ports  # noqa: E402


class FakeFleet(threading.Thread):
    """Sends 10 Hz heartbeats to ``gcs_port``: one socket per (system, component, type) in
    ``senders``; records every COMMAND_LONG each socket receives."""

    def __init__(self, gcs_port: int, senders):
        super().__init__(daemon=True)
        self.gcs = ("127.0.0.1", gcs_port)
        self.senders = []
        for system, component, mav_type in senders:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            self.senders.append((s, mavlink2.MAVLink(None, srcSystem=system, srcComponent=component), mav_type))
        self.commands: dict[int, list] = {}  # local port -> [(target system, command)]
        self.done = threading.Event()

    def port_of(self, i: int) -> int:
        return self.senders[i][0].getsockname()[1]

    def run(self):
        parser = mavlink2.MAVLink(None)
        parser.robust_parsing = True
        while not self.done.is_set():
            for s, mav, mav_type in self.senders:
                autopilot = mavlink2.MAV_AUTOPILOT_INVALID if mav_type == mavlink2.MAV_TYPE_GCS else 12
                s.sendto(mav.heartbeat_encode(mav_type, autopilot, 0, 0, 3).pack(mav), self.gcs)
                try:
                    while True:
                        data = s.recv(65536)
                        for m in parser.parse_buffer(data) or []:
                            if m.get_type() == "COMMAND_LONG":
                                self.commands.setdefault(s.getsockname()[1], []).append((m.target_system, m.command))
                except (BlockingIOError, OSError):
                    pass
            self.done.wait(0.1)

    def close(self):
        self.done.set()
        self.join(5.0)
        for s, _, _ in self.senders:
            s.close()


QUAD, GCS = mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_TYPE_GCS


@pytest.fixture
def fleet_factory():
    made = []

    def make(senders):
        port = free_udp_ports(1)[0]
        f = FakeFleet(port, senders)
        made.append(f)
        return f, f"udpin:127.0.0.1:{port}"

    yield make
    for f in made:
        f.close()


def _open(fleet, url, **kw):
    fleet.start()
    return open_autopilot(url, kw.pop("timeout_s", 3.0), **kw)


def test_the_only_vehicle_is_found_by_its_heartbeat_among_ground_stations_and_simulators(fleet_factory):
    fleet, url = fleet_factory([(4, 25, QUAD), (255, 190, GCS), (4, 1, QUAD), (9, 1, GCS)])
    with _open(fleet, url) as link:
        assert link.autopilot == (4, 1) and link.simulator == (4, 25)
        assert dict(link.vehicles) == {4: f"127.0.0.1:{fleet.port_of(2)}"}
        with pytest.raises(LinkError, match="no COMMAND_ACK from 4/1"):  # the fakes never answer
            link.command_long(mavlink2.MAV_CMD_NAV_LAND, retries=0, timeout_s=0.3)
    assert (4, mavlink2.MAV_CMD_NAV_LAND) in fleet.commands.get(fleet.port_of(2), [])


def test_two_vehicles_on_a_listening_port_are_an_error_naming_both(fleet_factory):
    fleet, url = fleet_factory([(1, 1, QUAD), (2, 1, QUAD)])
    with pytest.raises(LinkError) as info:
        _open(fleet, url)
    text = str(info.value)
    assert f"system 1 at 127.0.0.1:{fleet.port_of(0)}" in text and f"system 2 at 127.0.0.1:{fleet.port_of(1)}" in text
    assert "--sysid" in text


def test_sysid_picks_one_and_commands_go_to_it(fleet_factory):
    fleet, url = fleet_factory([(1, 1, QUAD), (2, 1, QUAD)])
    with _open(fleet, url, sysid=2) as link:
        assert link.autopilot == (2, 1)
        assert link.wait_heartbeat(2.0).get_srcSystem() == 2
        with pytest.raises(LinkError, match="no COMMAND_ACK from 2/1"):
            link.command_long(mavlink2.MAV_CMD_NAV_LAND, retries=0, timeout_s=0.3)
    # both sockets get what a udpin link sends; it was for system 2
    sent = [c for cmds in fleet.commands.values() for c in cmds]
    assert (2, mavlink2.MAV_CMD_NAV_LAND) in sent and all(t == 2 for t, _ in sent), sent


def test_a_sysid_nobody_has_names_the_vehicles_heard(fleet_factory):
    fleet, url = fleet_factory([(2, 1, QUAD)])
    with pytest.raises(LinkError, match=r"no HEARTBEAT from system 3 .*heard system 2 at 127\.0\.0\.1:\d+ instead"):
        _open(fleet, url, sysid=3, timeout_s=1.0)


def test_a_stranger_claiming_many_systems_cannot_grow_the_vehicle_table(fleet_factory):
    fleet, url = fleet_factory([(s, 1, QUAD) for s in range(10, 50)])
    with _open(fleet, url, sysid=49) as link:
        link.pump(0.5)
        assert len(link.vehicles) <= MAX_VEHICLES
        assert link.autopilot == (49, 1)


@pytest.mark.parametrize("value", ["0", "256", "-1", "x", "1.5"])
def test_bad_sysid_is_a_usage_error(value):
    out, err = io.StringIO(), io.StringIO()
    assert main(["arm", "--sysid", value], out=out, err=err) == 2
    assert "--sysid" in err.getvalue() and "Traceback" not in err.getvalue()


def test_instance_gives_both_processes_its_ports_and_system_id(tmp_path):
    sim, gcs_local, api_local, api, gcs = free_udp_ports(5)
    n = 2
    argv = [sys.executable, "-m", "autopilot", "-i", str(n), "--no-log"]
    argv += ["--sim-port", str(sim - n), "--gcs-local-port", str(gcs_local - n), "--gcs-port", str(gcs)]
    argv += ["--api-local-port", str(api_local - n), "--api-port", str(api - n)]
    ap = ChildProcess("autopilot", argv, tmp_path / "ap.out", tmp_path / "ap.err", cwd=REPO_ROOT)
    simp = ChildProcess(
        "sim", [sys.executable, "-m", "simulator", "-i", str(n), "--port", str(sim - n)], tmp_path / "sim.err"
    )
    try:
        simp.wait_stderr("sitl-sim: UDP", 60.0)
        assert f"sitl-sim: UDP 127.0.0.1:{sim}, system {n + 1}," in simp.stderr_text()
        deadline = time.monotonic() + 60.0
        while "sitl-autopilot: system" not in ap.stderr_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        line = re.search(r"sitl-autopilot: system .*", ap.stderr_text())
        assert line, ap.tail()
        assert line.group(0).startswith(
            f"sitl-autopilot: system {n + 1}, sim 127.0.0.1:{sim} from "
        ) and f", gcs {gcs_local}->127.0.0.1:{gcs}, api {api_local}->{api}," in line.group(0), line.group(0)
    finally:
        ap.stop()
        simp.stop()
