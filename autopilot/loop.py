"""The autopilot's fixed-rate loop: the only place in ``autopilot`` that reads the wall clock,
through an injected clock (:class:`SystemClock` in production: ``monotonic() -> s``,
``unix_us() -> us``).

:class:`Runner` is the select loop around the autopilot core (:class:`autopilot.core.Autopilot`)
and its MAVLink node: simulator datagrams first, then at most ``gcs_batch`` MAVLink frames (not
datagrams) per ground link per iteration (and within each link's frame allowance: a link out of
it is left out of ``select``, :meth:`GroundLink.ready`), telemetry on the autopilot clock,
wall-clock housekeeping (simulator-loss failsafe after COM_SIM_LOSS_T, datalink failsafes,
heartbeat while time stands still, tlog flush every TLOG_FLUSH_S of wall time, which bounds what
a SIGKILL loses; a tlog failure is reported once, by STATUSTEXT and on stderr, and the loop
flies on). In lockstep the simulator's HIL_SENSOR drives each step; on the wall clock
(``--no-lockstep``) the loop steps on its own deadlines and a due deadline is served before
pending datagrams (a simulator state that arrived just before it is used from the next step on;
it no longer delays this one). It measures its own timing (:class:`autopilot.timing.LoopTiming`:
step period percentiles, missed deadlines, busy share), published once per second and in the
exit summary, and collects garbage itself (``sitl_common.process_tuning.GcPacer``) where a pause
costs nothing: right after a step's command went out.
"""

from __future__ import annotations

import math
import select
import sys
from collections.abc import Callable

from autopilot.core import Autopilot
from autopilot.mavlink.modes import MAV_SEVERITY
from autopilot.timing import LoopTiming
from autopilot.vehicle.decisions import Level
from sitl_common.process_tuning import GcPacer
from sitl_common.wall_clock import WallClock

TLOG_FLUSH_S = 0.1  # records a SIGKILL may lose [s of wall time]; one write() per flush
LINK_CHECK_S = 0.02
SELECT_TIMEOUT_S = 0.01
GC_SLACK_S = 0.001  # wall-clock mode: collect garbage only when the next deadline is this far off


SystemClock = WallClock  # the production wall clock (sitl_common.wall_clock)


class Runner:
    """The select loop (module docstring). ``stop()`` ends it within ~10 ms.

    Loop timing (:class:`LoopTiming`, :attr:`timing`) goes to the ground links once per second
    (``node.send_loop_timing``) and into ``SYS_STATUS.load``; garbage is collected by a
    :class:`sitl_common.process_tuning.GcPacer` right after a step's command went out (a no-op unless the
    process switched the automatic collector off, see ``gc_after_startup``).
    """

    def __init__(
        self,
        autopilot: Autopilot,
        node,
        clock=SystemClock,
        *,
        gcs_batch: int = 16,
        stop: Callable[[], bool] = lambda: False,
    ):
        self.ap = autopilot
        self.node = node
        self.clock = clock
        self.gcs_batch = int(gcs_batch)
        self.stop = stop
        self.stop_requested = False
        self._last_hil_wall = -math.inf
        self._next_flush = 0.0
        self._next_link_check = 0.0
        self.timing = LoopTiming(autopilot.period_s, clock.monotonic())
        self._gc = GcPacer()

    def request_stop(self, *_args) -> None:
        self.stop_requested = True

    def run(self, duration_s: float | None = None) -> dict:
        ap, node, clock = self.ap, self.node, self.clock
        sim_sock = node.sim.sock
        socks = [sim_sock] + [lk.sock for lk in node.gcs_links]
        gcs_links = node.gcs_links
        start = clock.monotonic()
        next_deadline = start
        node.send_heartbeat()
        while not (self.stop_requested or self.stop()):
            wall = clock.monotonic()
            if duration_s is not None and wall - start >= duration_s:
                break
            self._housekeeping(wall)
            timeout = SELECT_TIMEOUT_S
            pending = node.ground_pending()
            watched = socks
            for link in gcs_links:  # a link out of its frame allowance is not read: the kernel drops
                if not link.ready(wall):
                    watched = [s for s in watched if s is not link.sock]
                    timeout = min(timeout, link.wait_s(wall))
            if pending:  # frames of a datagram read earlier wait: no sleeping
                timeout = 0.0
            elif not ap.lockstep:
                timeout = min(timeout, max(0.0, next_deadline - wall))
            try:
                readable, _, _ = select.select(watched, [], [], timeout)
            except InterruptedError:
                continue
            if not ap.lockstep:
                # the deadline first: a simulator datagram that arrived just before it waits the
                # step's ~100 us instead of delaying the step (the pair's clocks drift through
                # each other's phase, which made every other period late by the handling time)
                next_deadline = self._wall_clock_step(start, next_deadline)
            if sim_sock in readable:
                self._service_sim()
            for link in gcs_links:
                if link.sock in readable or (pending and link.pending):
                    node.poll_gcs(self.gcs_batch, (link,))
        return ap.stats

    def _wall_clock_step(self, start: float, next_deadline: float) -> float:
        """Wall-clock mode: the control step when its deadline has come; returns the next one."""
        ap, node, clock = self.ap, self.node, self.clock
        wall = clock.monotonic()
        if wall < next_deadline:
            return next_deadline
        missed = int((wall - next_deadline) / ap.period_s)
        if missed:
            ap.stats["overruns"] += missed
            self.timing.missed(missed)
        next_deadline += (missed + 1) * ap.period_s
        ap.now_s = wall - start
        self.timing.step(wall)
        ap.step(wall)
        node.send_telemetry(ap.now_s)
        node.flush_events()
        done = clock.monotonic()
        self.timing.busy(done - wall)
        if next_deadline - done > GC_SLACK_S:  # never collect or report into the next deadline
            self._gc.maybe_collect(done)
            self._report_timing(done)
        return next_deadline

    def _report_timing(self, wall: float) -> None:
        report = self.timing.window(wall)
        if report is not None:
            self.ap.stats["load_permille"] = int(round(1000.0 * report["load"]))
            self.node.send_loop_timing(report, jitter=not self.ap.lockstep)

    def _service_sim(self) -> None:
        ap, node = self.ap, self.node
        clock = self.clock
        wall = clock.monotonic()
        # one datagram per readiness: in lockstep the simulator sends one per exchange, and a
        # second read would only hit an empty socket (a syscall per exchange); more queued
        # datagrams make the next select() return at once
        exchanges = node.read_sim(1)
        if not exchanges:
            return
        timing = self.timing
        for time_usec, state, specific_force in exchanges:
            result = ap.hil_sensor(time_usec, state, wall, specific_force, node.hil)
            if result == "dropped":  # a time out of range (autopilot.core): no reply, nothing changed
                node.statustext("simulator time out of range: state dropped")
                continue
            self._last_hil_wall = wall  # only accepted states keep the simulator link up
            if not ap.commander.sim_ok:
                ap.commander.set_sim_link(True)
            if ap.lockstep and result != "held":
                timing.step(wall)
            node.send_actuators(time_usec, ap.controls, ap.actuator_flags)
            if result == "reset":
                node.reset_streams(ap.now_s)
                node.statustext("simulator time went back to near zero: clock reset", throttle=False)
            if ap.lockstep:
                node.send_telemetry(ap.now_s)
        node.flush_events()
        done = clock.monotonic()
        timing.busy(done - wall)
        if ap.lockstep:
            self._gc.maybe_collect(done)  # the simulator is computing now: our pause costs nothing

    def _housekeeping(self, wall: float) -> None:
        if wall < self._next_link_check:  # every iteration: one comparison until something is due
            return
        ap, node = self.ap, self.node
        cmd = ap.commander
        if ap.lockstep:  # wall-clock mode reports right after a step, where the slack is
            self._report_timing(wall)
            if wall - self._last_hil_wall > 1.0:  # no simulator: nothing else would collect
                self._gc.maybe_collect(wall)
        self._next_link_check = wall + LINK_CHECK_S
        if cmd.sim_ok and wall - self._last_hil_wall > float(ap.params["COM_SIM_LOSS_T"]):
            self._service_sim()  # our own stall (a loaded machine) is not the simulator's silence: read first
            if wall - self._last_hil_wall > float(ap.params["COM_SIM_LOSS_T"]):
                cmd.set_sim_link(False)
        cmd.check_links(ap.now_s, wall)
        node.housekeeping()
        if wall >= self._next_flush:
            self._next_flush = wall + TLOG_FLUSH_S
            if node.tlog is not None:
                problem = node.tlog.flush()
                if problem:  # once: logging is off from here on, the vehicle flies on
                    print(f"sitl-autopilot: {problem} ({node.tlog.path})", file=sys.stderr, flush=True)
                    node.statustext(problem, MAV_SEVERITY[Level.ERROR], throttle=False)
