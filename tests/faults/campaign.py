"""The fault campaign's instruments: a stranger's socket, a monitor of what the genuine ground
station sees, process probes (UDP ports, RSS) and the tlog checker, and the figures table.

Every case flies the real processes (``integration.harness``) on loopback, hovering at
:data:`HOVER_ALT_M`, attacks them, and records per case (:class:`Figures`):

- ``hb_gap_max_s``: the longest wall-time gap between the autopilot's HEARTBEATs at the genuine
  ground station during the case (a stalled loop or a redirected link shows here);
- ``hold_err_max_m``: the largest distance from the hover point over the case (simulated time);
- ``sim_rate``: simulated seconds per wall second during the attack, against ``sim_rate_before``
  (a stall shows here; lockstep runs ``--speed max``);
- ``to_stranger``: datagrams the attacker received back;
- ``rss_growth_mb`` (each process), ``tlog_growth_kb``;
- ``tlog_records_lost``: records of the autopilot's tlog that pymavlink cannot read after the
  case (torn or corrupt), when the case checks the log.

``FAULTS_FULL=1`` (``make faults``) runs every case at full size; ``make test`` runs the same
cases reduced (:func:`scaled`). ``FAULTS_FIGURES=path.json`` writes the figures there
(``make faults`` turns them into docs/reliability.md with ``tests/faults/report.py``).
"""

from __future__ import annotations

import json
import math
import os
import socket
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink import mavutil

HOST = "127.0.0.1"
HOVER_ALT_M = 3.0
FULL = os.environ.get("FAULTS_FULL") == "1"
# A flood slows lockstep (the attacker takes a CPU of two, and each frame costs the target
# something) but must not stop it: simulated time keeps at least this share of its rate before.
MIN_RATE_SHARE = 0.05


def scaled(reduced: int, full: int) -> int:
    """The size of a case: ``full`` under ``make faults``, ``reduced`` in ``make test``."""
    return full if FULL else reduced


# ----------------------------------------------------------------------------- processes
def udp_ports(pid: int) -> set[int]:
    """The local UDP ports of process ``pid`` (Linux: its socket inodes in /proc/net/udp)."""
    inodes = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    ports = set()
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        cols = line.split()
        if cols[9] in inodes:
            ports.add(int(cols[1].split(":")[1], 16))
    return ports


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def tlog_check(path: Path) -> tuple[int, int]:
    """(records framed in the file, records pymavlink reads) of a .tlog (8-byte stamp + one
    frame per record), both of one snapshot of the file (a live log keeps growing). A torn last
    record (a kill mid-write) is counted as framed."""
    data = path.read_bytes()
    with tempfile.NamedTemporaryFile(suffix=".tlog") as snap:
        snap.write(data)
        snap.flush()
        return _framed(data), _parsed(snap.name)


def _framed(data: bytes) -> int:
    framed, i = 0, 0
    while i + 8 < len(data):
        magic = data[i + 8]
        if magic == 0xFD and i + 10 < len(data):
            n = 12 + data[i + 9] + (13 if data[i + 10] & 1 else 0)
        elif magic == 0xFE and i + 9 < len(data):
            n = 8 + data[i + 9]
        else:
            break
        framed += 1
        i += 8 + n
    return framed


def _parsed(path: str) -> int:
    conn = mavutil.mavlink_connection(path, dialect="common")  # as mavlogdump.py reads it
    parsed = 0
    try:
        while conn.recv_match(blocking=False) is not None:
            parsed += 1
    finally:
        conn.close()
    return parsed


# ----------------------------------------------------------------------------- the attacker
class Stranger:
    """A socket on an ephemeral loopback port that nobody has heard of."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((HOST, 0))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.setblocking(False)
        self.sent = 0
        self.received = 0

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    def send(self, data: bytes, port: int) -> None:
        try:
            self.sock.sendto(data, (HOST, port))
            self.sent += 1
        except OSError:  # a full buffer: the attack is best effort
            pass

    def drain(self) -> int:
        """Datagrams received since the last call (and counts them in :attr:`received`)."""
        n = 0
        while True:
            try:
                self.sock.recvfrom(65536)
            except (BlockingIOError, ConnectionRefusedError):
                break
            n += 1
        self.received += n
        return n

    def close(self) -> None:
        self.sock.close()


# ----------------------------------------------------------------------------- what the GCS sees
@dataclass
class Monitor:
    """Observes the genuine ground station's traffic (a :class:`integration.harness.Gcs`
    observer): autopilot HEARTBEAT arrival times, LOCAL_POSITION_NED in simulated time. Times
    are the kernel's receive times (``link`` with kernel timestamps) [s since the epoch], so a
    test that reads late does not make a gap."""

    link: object
    hover_ned_m: tuple
    heartbeats_wall_s: list = field(default_factory=list)
    positions: list = field(default_factory=list)  # (wall s, sim s, x, y, z)

    def __call__(self, m) -> None:
        if m.get_srcComponent() != 1:
            return
        t = m.get_type()
        if t == "HEARTBEAT":
            self.heartbeats_wall_s.append(self.link.rx_wall_s)
        elif t == "LOCAL_POSITION_NED":
            self.positions.append((self.link.rx_wall_s, m.time_boot_ms * 1e-3, m.x, m.y, m.z))

    def hb_gap_max_s(self, since_wall_s: float, until_wall_s: float) -> float:
        ts = [since_wall_s] + [t for t in self.heartbeats_wall_s if since_wall_s <= t <= until_wall_s] + [until_wall_s]
        return max(b - a for a, b in zip(ts, ts[1:]))

    def hold_err_max_m(self, since_wall_s: float) -> float:
        errs = [math.dist(p[2:], self.hover_ned_m) for p in self.positions if p[0] >= since_wall_s]
        return max(errs) if errs else math.inf

    def sim_rate(self, since_wall_s: float, until_wall_s: float) -> float:
        """Simulated seconds per wall second between the two wall times."""
        win = [p for p in self.positions if since_wall_s <= p[0] <= until_wall_s]
        if len(win) < 2 or win[-1][0] <= win[0][0]:
            return 0.0
        return (win[-1][1] - win[0][1]) / (win[-1][0] - win[0][0])


# ----------------------------------------------------------------------------- the figures
class Figures:
    """Per-case figures, written as JSON to ``FAULTS_FIGURES`` at the end of the session."""

    def __init__(self, path: str | None):
        self.path = Path(path) if path else None
        self.cases: dict[str, dict] = {}
        self._open: list[str] = []  # recorded by the running test, waiting for its outcome

    def record(self, case: str, must_hold: str, **values) -> None:
        """Figures of ``case`` (recorded before the test asserts, so a failure has them too)."""
        clean = {k: (round(v, 4) if isinstance(v, float) and math.isfinite(v) else v) for k, v in values.items()}
        self.cases[case] = {"must_hold": must_hold, "full": FULL, "result": "not finished", **clean}
        self._open.append(case)

    def outcome(self, result: str) -> None:
        """The running test's outcome ('passed', 'failed') for the cases it recorded."""
        for case in self._open:
            self.cases[case]["result"] = result
        self._open.clear()

    def write(self) -> None:
        if self.path is None or not self.cases:
            return
        old = json.loads(self.path.read_text()) if self.path.exists() else {}
        old.update(self.cases)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text(json.dumps(old, indent=1, sort_keys=True) + "\n")
