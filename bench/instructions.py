"""Instructions per lockstep exchange, counted by valgrind's callgrind: a cost that does not move
with the machine (issue 21), for the autopilot's side and the simulator's side separately, and
for a bare pymavlink HIL exchange counted the same way.

    .venv/bin/python bench/instructions.py [--n 400] [--out bench/instructions.json]
    .venv/bin/python bench/instructions.py --check bench/instructions_baseline.json   # exit 1 if > +10 %

What is counted. One process holds three identical replicas of the lockstep pair, built as
``gcs_tools.runners.inprocess`` builds its run (``paper-2a``, the paper's law, 250 Hz exchanges, 1 kHz
physics, taken off into the scenario), but joined by the processes' own link code: the
simulator's :class:`simulator.mavlink.link.SimLink` (``send_state``, truth, battery, ``receive``)
with the lockstep loop's per-exchange calls, and the autopilot's
:class:`autopilot.mavlink.node.AutopilotNode` with :meth:`autopilot.loop.Runner._service_sim`
(read the state datagram, decode, estimator / commander / controller / allocation, the
HIL_ACTUATOR_CONTROLS reply, the telemetry due at this exchange, encoded for both ground links).
The sockets are replaced by in-memory queues (``_FakeSocket``): no system calls, no kernel
time, no select loop, no wall-clock housekeeping (heartbeat floor, link checks: once per 20 ms
of wall time, not per exchange) and no garbage collection (switched off as ``sitl-*`` do after
start-up; their paced collections are not counted). Phases, each ``--n`` exchanges, separated by
callgrind dumps (``--dump-before=getppid``: every ``os.getppid()`` call closes a segment):

- ``exchange``: replica 1 runs whole exchanges and records the datagrams both ways;
- ``simulator``: replica 2's simulator side alone, answered by the recorded replies;
- ``autopilot``: replica 3's autopilot side alone, fed the recorded state datagrams;
  (both replayed sides are checked to produce what was recorded: the simulator the same
  bytes, the autopilot the same reply payloads; the same flight)
- ``pymavlink_sim_encode`` / ``pymavlink_autopilot`` / ``pymavlink_sim_decode``: the bare
  exchange of ``bench/udp_floor.py`` (ODOMETRY + HIL_STATE_QUATERNION + HIL_SENSOR encoded by
  pymavlink, parsed by ``parse_buffer``, HIL_ACTUATOR_CONTROLS back and parsed) split the same
  way; its simulator side is the encode plus the decode.

Instructions are callgrind's ``Ir`` (instructions executed in user space, the interpreter's and
the compiled kernels' alike), per exchange = segment / n. Numba: the kernels are loaded from the
warm ``.numba_cache`` (the script runs once without valgrind first) and the first 250 exchanges
run before counting, so neither compilation nor loading is counted. ``PYTHONHASHSEED=0``.
No breakdown by function group: callgrind's inclusive counts of CPython's C frames do not map
onto the Python functions without a Python-aware profiler, and a pure-Python tracing count would
not be instructions.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

BENCH = Path(__file__).resolve().parent
REPO = BENCH.parent
BASELINE = BENCH / "instructions_baseline.json"
PHASES = ("exchange", "simulator", "autopilot", "pymavlink_sim_encode", "pymavlink_autopilot", "pymavlink_sim_decode")
WARMUP = 250
GROWTH_LIMIT = 0.10  # the guard: instructions per exchange more than this above the baseline fail
SIM_ADDR, AP_SIM_ADDR = ("127.0.0.1", 4560), ("127.0.0.1", 40001)
GCS_ADDR, API_ADDR = ("127.0.0.1", 18570), ("127.0.0.1", 14580)


class _FakeSocket:
    """A UDP socket's calls the links make, on in-memory queues: ``sendto`` hands the datagram to
    the socket registered for the address (or drops it), ``recvfrom`` pops one or raises
    BlockingIOError as a non-blocking socket does."""

    registry: dict = {}

    def __init__(self, addr: tuple, record: list | None = None):
        self.addr = addr
        self.inbox: collections.deque = collections.deque()
        self.record = record

    def setblocking(self, flag: bool) -> None:
        pass

    def getsockname(self) -> tuple:
        return self.addr

    def sendto(self, buf: bytes, addr) -> int:
        if self.record is not None:
            self.record.append(buf)
        peer = self.registry.get(addr)
        if peer is not None:
            peer.inbox.append((buf, self.addr))
        return len(buf)

    def recvfrom(self, n: int):
        try:
            return self.inbox.popleft()
        except IndexError:
            raise BlockingIOError from None

    def close(self) -> None:
        pass


class _Replica:
    """One lockstep pair in this process (module docstring)."""

    def __init__(self):
        from autopilot.loop import Runner, SystemClock
        from autopilot.mavlink.node import AutopilotNode
        from autopilot.mavlink.transport import Link
        from gcs_tools.runners.inprocess import InMemoryHil, prepare, take_off_into_scenario
        from simulator.loop import _Publisher
        from simulator.mavlink.link import SimLink
        from simulator.scenario import load_scenario
        from sitl_common.vehicle_config import DEFAULT_VEHICLE, load_vehicle

        scenario = load_scenario("paper-2a")
        self.session, self.ap = prepare(scenario, "paper", 250.0, 1000.0, None, load_vehicle(DEFAULT_VEHICLE))
        take_off_into_scenario(self.session, self.ap, InMemoryHil(self.ap.estimating), scenario)
        self.to_ap: list[bytes] = []  # what the simulator sent the autopilot
        self.to_sim: list[bytes] = []  # what the autopilot sent the simulator
        self.by_exchange: list[tuple] = []  # (to_ap, to_sim) datagrams of each exchange
        sim_sock = _FakeSocket(SIM_ADDR, self.to_ap)
        self.link = SimLink(sim_sock, self.session)
        self.link.hil_peer = AP_SIM_ADDR
        links = []
        for name, addr, peer in (("sim", AP_SIM_ADDR, SIM_ADDR), ("gcs", GCS_ADDR, ("127.0.0.1", 14550)),
                                 ("api", API_ADDR, ("127.0.0.1", 14540))):  # fmt: skip
            lk = Link(name, ("127.0.0.1", 0), peer, gcs_side=name != "sim")
            lk.sock.close()
            lk.sock = _FakeSocket(addr, self.to_sim if name == "sim" else None)
            links.append(lk)
        self.node = AutopilotNode(self.ap, links[0], links[1:], SystemClock.unix_us, SystemClock.monotonic)
        self.runner = Runner(self.ap, self.node, SystemClock)
        self.ap_sock, self.sim_sock = links[0].sock, sim_sock
        self.registry = {AP_SIM_ADDR: links[0].sock, SIM_ADDR: sim_sock}
        self.pub = _Publisher(self.link, self.session, int(round(250.0 / 50.0)))  # sitl-sim's --truth-rate 50

    def activate(self, *without: tuple) -> None:
        """Route between this replica's sockets (except to the addresses ``without``: dropped)."""
        _FakeSocket.registry = {a: s for a, s in self.registry.items() if a not in without}

    # the simulator's per-exchange calls (simulator.loop.run_lockstep without its clock)
    def sim_send(self) -> None:
        self.pub.send(True)

    def sim_receive(self) -> None:
        from simulator.loop import _apply, _drain

        session = self.session
        replies = self.link.receive(0.0, 0.0)
        match = next(r for r in replies if r.time_usec == session.time_usec)
        _apply(self.link, session, match)
        session.advance()
        _drain(self.link, session)
        self.pub.refresh()

    def autopilot_side(self) -> None:
        """What the autopilot's loop does for the datagrams of one exchange: one
        ``_service_sim`` per datagram (the state; truth and battery when due), as per readiness."""
        inbox, service = self.ap_sock.inbox, self.runner._service_sim
        while inbox:
            service()

    def exchange(self) -> None:
        k, j = len(self.to_ap), len(self.to_sim)
        self.sim_send()
        self.autopilot_side()
        self.by_exchange.append((self.to_ap[k:], self.to_sim[j:]))
        self.sim_receive()


def _bare_pymavlink():
    """bench/udp_floor.py's bare exchange, without its sockets: (sim side encode, autopilot side,
    sim side decode) as three callables."""
    import math

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import common as mavlink2

    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    peer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    nan_first = [math.nan] + [0.0] * 20
    odom = mav.odometry_encode(0, mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_BODY_FRD, 0.0, 0.0, 0.0,
                               [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nan_first, list(nan_first), 0,
                               mavlink2.MAV_ESTIMATOR_TYPE_UNKNOWN, 100)  # fmt: skip
    hsq = mav.hil_state_quaternion_encode(0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    sensor = mav.hil_sensor_encode(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0x1FFF, 0)
    act = peer.hil_actuator_controls_encode(0, [0.0] * 16, 128, 1)
    act_id, sensor_id = mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS, mavlink2.MAVLINK_MSG_ID_HIL_SENSOR
    state = {"t": 0}

    def sim_encode() -> list[bytes]:
        t = state["t"] = state["t"] + 4000
        k = t * 1e-6
        odom.time_usec = hsq.time_usec = sensor.time_usec = t
        odom.x, odom.y, odom.z = 2.0 * math.cos(k), 2.0 * math.sin(k), -2.5
        odom.q = [1.0, 0.0, 0.0, 0.0]
        odom.vx, odom.vy, odom.vz = 0.1, 10.5, 0.0
        hsq.lat, hsq.lon, hsq.alt = 473977420 + int(k), 85455940, 490500
        sensor.xacc, sensor.yacc, sensor.zacc = 0.01, -0.02, -9.81
        return [m.pack(mav) for m in (odom, hsq, sensor)]

    def autopilot(datagrams: list[bytes]) -> bytes | None:
        out = None
        for data in datagrams:
            for msg in peer.parse_buffer(data) or ():
                if msg.get_msgId() == sensor_id:
                    act.time_usec = msg.time_usec
                    act.controls = [0.5, 0.5, 0.5, 0.5] + [0.0] * 12
                    out = act.pack(peer)
        return out

    def sim_decode(reply: bytes) -> bool:
        t = state["t"]
        return any(m.get_msgId() == act_id and m.time_usec == t for m in (mav.parse_buffer(reply) or ()))

    return sim_encode, autopilot, sim_decode


def child(n: int) -> int:
    """The measured process (module docstring); prints a JSON line of checks."""
    from sitl_common.process_tuning import gc_after_startup

    reps = [_Replica() for _ in range(3)]
    for r in reps:  # the same warm-up for each: identical states at the start of counting
        r.activate()
        for _ in range(WARMUP):
            r.exchange()
        r.to_ap.clear()
        r.to_sim.clear()
        r.by_exchange.clear()
    sim_encode, bare_ap, sim_decode = _bare_pymavlink()
    for _ in range(WARMUP):
        sim_decode(bare_ap(sim_encode()))
    gc_after_startup()
    mark = os.getppid

    a, b, c = reps
    a.activate()
    mark()  # ---- exchange
    for _ in range(n):
        a.exchange()
    mark()  # ---- simulator side alone, answered by replica 1's replies
    b.activate(AP_SIM_ADDR)  # the state datagrams are recorded, not delivered
    inbox = b.sim_sock.inbox
    for _, answers in a.by_exchange:
        b.sim_send()
        inbox.extend((data, AP_SIM_ADDR) for data in answers)
        b.sim_receive()
    mark()  # ---- autopilot side alone, fed replica 1's state datagrams
    c.activate(SIM_ADDR)  # the replies are recorded, not delivered
    inbox = c.ap_sock.inbox
    for states, _ in a.by_exchange:
        inbox.extend((data, SIM_ADDR) for data in states)
        c.autopilot_side()
    mark()  # ---- bare pymavlink, simulator side (encode, then decode of the recorded replies)
    encoded = [sim_encode() for _ in range(n)]
    mark()  # ---- bare pymavlink, autopilot side
    replies = [bare_ap(d) for d in encoded]
    mark()  # ---- bare pymavlink, simulator side: the replies decoded
    decoded = [sim_decode(r) for r in replies]
    mark()
    ok_decode = decoded[-1]  # only the last reply's time is the current one
    checks = {
        "n": n,
        "simulator_replay_same_bytes": b.to_ap == a.to_ap,
        # payloads (not the sequence byte and CRC): frames sent on wall-clock timing (throttled
        # texts) shift the node's one MAVLink sequence counter, and under callgrind wall time runs slowly
        "autopilot_replay_same_replies": [d[10:-2] for d in c.to_sim] == [d[10:-2] for d in a.to_sim],
        "state_datagrams": len(a.to_ap),
        "replies": len(a.to_sim),
        "bare_reply_ok": ok_decode,
    }
    print("CHECKS " + json.dumps(checks), flush=True)
    return 0


def _segments(out_dir: Path) -> list[int]:
    """Ir of each dump, in order (cg.out.1 = start-up to the first mark)."""
    files = sorted(out_dir.glob("cg.out.*"), key=lambda p: int(p.suffix[1:]))
    return [int(re.search(r"^summary:\s+(\d+)", f.read_text(), re.M).group(1)) for f in files]


def measure(n: int = 400) -> dict:
    env = dict(os.environ, PYTHONHASHSEED="0", MAVLINK20="1")
    env.pop("DIFFTRAJ_NO_JIT", None)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "--n", str(n)]
    warm = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=600)  # fills the JIT cache
    if warm.returncode != 0:
        raise RuntimeError(f"the in-process exchange failed:\n{warm.stderr[-3000:]}")
    with tempfile.TemporaryDirectory() as tmp:
        vg = ["valgrind", "--tool=callgrind", "--dump-before=getppid", f"--callgrind-out-file={tmp}/cg.out"]
        run = subprocess.run(vg + cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=7200)
        if run.returncode != 0:
            raise RuntimeError(f"callgrind run failed:\n{run.stderr[-3000:]}")
        seg = _segments(Path(tmp))
    checks = json.loads(next(ln for ln in run.stdout.splitlines() if ln.startswith("CHECKS "))[7:])
    if len(seg) != 1 + len(PHASES):  # start-up, then the phases
        raise RuntimeError(f"expected {len(PHASES) + 1} callgrind dumps, got {len(seg)}")
    per = {ph: seg[1 + i] / n for i, ph in enumerate(PHASES)}
    bare = per["pymavlink_sim_encode"] + per["pymavlink_autopilot"] + per["pymavlink_sim_decode"]
    return {
        "n_exchanges": n,
        "instructions_per_exchange": {k: round(v) for k, v in per.items()},
        "stack_sides_sum": round(per["simulator"] + per["autopilot"]),
        "bare_pymavlink_exchange": round(bare),
        "bare_pymavlink_autopilot_side": round(per["pymavlink_autopilot"]),
        "ratio_stack_to_bare": round(per["exchange"] / bare, 3),
        "ratio_autopilot_side_to_bare_autopilot_side": round(per["autopilot"] / per["pymavlink_autopilot"], 3),
        "checks": checks,
        "numba": "JIT, cache warm (run once before), warm-up exchanges not counted",
        "valgrind": subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip(),
        "python": sys.version.split()[0],
    }


def check(result: dict, baseline: dict) -> list[str]:
    """The guard: every phase within +GROWTH_LIMIT of the baseline (shrinking is fine)."""
    bad = []
    for phase in ("exchange", "simulator", "autopilot"):
        got, base = result["instructions_per_exchange"][phase], baseline["instructions_per_exchange"][phase]
        if got > base * (1.0 + GROWTH_LIMIT):
            bad.append(f"{phase}: {got} instructions per exchange, baseline {base} (+{100 * (got / base - 1):.1f} %)")
    return bad


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=400, help="exchanges per phase")
    p.add_argument("--out", type=Path, help="write the result as JSON here")
    p.add_argument("--check", type=Path, help="compare with this baseline: exit 1 over +10 %%")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        return child(args.n)
    res = measure(args.n)
    text = json.dumps(res, indent=1)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    if args.check:
        bad = check(res, json.loads(args.check.read_text()))
        for line in bad:
            print(f"instructions: {line}", file=sys.stderr)
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    for _p in (str(REPO), str(BENCH)):
        if _p not in sys.path:
            sys.path.insert(0, _p)
    sys.exit(main())
