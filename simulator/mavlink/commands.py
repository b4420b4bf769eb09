"""``COMMAND_LONG`` / ``COMMAND_INT`` at the simulator (component 25); ``COMMAND_ACK`` to the
sender, target fields set to it.

Every command addressed to component 25 is acknowledged; broadcast (component 0) commands only
when known here, so the vehicle's own commands never get a second, UNSUPPORTED ack.
- ``MAV_CMD_DO_PAUSE_CONTINUE`` (193): param1 0 = pause simulated time, 1 = continue; else
  DENIED. The pause belongs to its sender (:mod:`simulator.pause_lease`, :attr:`SimCommands.pause`).
- ``MAV_CMD_USER_1`` (31010, ``sitl_common.sim_commands.MAV_CMD_SCHEDULE_SIM_CHANGE``): schedule
  a SIM_* change at simulated time T (param1 the parameter's index, param2 the value, param3 T
  [s], NaN = now); DENIED with a STATUSTEXT when the session refuses it.
- ``MAV_CMD_INJECT_FAILURE`` (420), addressed to component 25 only: :mod:`simulator.failure_command`.
- anything else: ``MAV_RESULT_UNSUPPORTED``.
Parameters are checked before either handler (:mod:`sitl_common.command_params`). With a pair
secret, a known command from anyone but the HIL peer is DENIED (the link's ``refuse_change``).
A handler that raises is answered ``MAV_RESULT_FAILED`` with a fixed STATUSTEXT; the exception
goes to ``on_error`` (stderr, counted), never to the network.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from simulator.failure_command import inject_failure
from simulator.mavlink.ports import Address, LinkPort, SessionPort
from simulator.pause_lease import PauseLease
from sitl_common.command_params import command_params, param_problem
from sitl_common.failures import MAV_CMD_INJECT_FAILURE
from sitl_common.params import ParamError
from sitl_common.sim_commands import MAV_CMD_DO_PAUSE_CONTINUE, MAV_CMD_SCHEDULE_SIM_CHANGE


class SimCommands:
    """The commands on ``session``, answered through ``link``; ``on_error(what, exc, now_s)``
    reports a handler's exception."""

    def __init__(self, session: SessionPort, link: LinkPort, on_error: Callable[[str, BaseException, float], None]):
        self.session = session
        self.link = link
        self.on_error = on_error
        self.pause = PauseLease()

    def on_command(self, msg: Any, is_int: bool, src: tuple[int, int], addr: Address, now_s: float = 0.0) -> None:
        """One COMMAND_LONG (``is_int`` False) or COMMAND_INT from ``src`` = (system, component)."""
        link, session = self.link, self.session
        if not link.targets_us(msg.target_system, msg.target_component):
            return
        direct = msg.target_component == link.component_id
        cmd = msg.command
        detail = 0  # COMMAND_ACK result_param2
        known = cmd in (MAV_CMD_DO_PAUSE_CONTINUE, MAV_CMD_SCHEDULE_SIM_CHANGE) or (
            cmd == MAV_CMD_INJECT_FAILURE and direct
        )
        if known and link.refuse_change(f"command {cmd}", addr):
            result = mavlink2.MAV_RESULT_DENIED
        elif known:
            try:
                if cmd == MAV_CMD_INJECT_FAILURE:
                    result, detail, reason = inject_failure(command_params(msg, is_int), session)
                    if reason:
                        link.send_statustext(reason, to=addr)
                    while session.messages:  # "failure injected: ..." to everyone now, also while paused
                        link.send_statustext(session.messages.pop(0))
                else:
                    result = self.known_command(cmd, command_params(msg, is_int), addr, src, now_s)
            except Exception as exc:  # one ACK all the same; the exception to stderr only
                self.on_error(f"command {cmd}", exc, now_s)
                link.send_statustext(f"command {cmd} failed: internal error", to=addr)
                result = mavlink2.MAV_RESULT_FAILED
        elif direct:
            result = mavlink2.MAV_RESULT_UNSUPPORTED
        else:
            return  # a broadcast command for someone else
        link.reply_msg(link.mav.command_ack_encode(cmd, result, 0, detail, src[0], src[1]), addr)

    def known_command(
        self,
        cmd: int,
        params: list[float | None],
        addr: Address,
        src: tuple[int, int] | None = None,
        now_s: float = 0.0,
    ) -> int:
        """DO_PAUSE_CONTINUE or the schedule command, ``params`` = param1..7 (None = NaN = unset);
        ``src``: the sender's (system, component), who owns a pause."""
        problem = param_problem(params)
        if problem is not None:
            self.link.send_statustext(f"command {cmd} denied: {problem}", to=addr)
            return mavlink2.MAV_RESULT_DENIED
        if cmd == MAV_CMD_SCHEDULE_SIM_CHANGE:
            return self._schedule(params, addr)
        p1 = params[0]
        if p1 == 0.0 or p1 == 1.0:
            self.session.set_paused(p1 == 0.0)
            if p1 == 0.0 and src is not None:
                self.pause.paused_by(src, now_s)
            else:
                self.pause.release()
            return mavlink2.MAV_RESULT_ACCEPTED
        shown = math.nan if p1 is None else p1
        self.link.send_statustext(f"DO_PAUSE_CONTINUE param1 must be 0 or 1, got {shown}", to=addr)
        return mavlink2.MAV_RESULT_DENIED

    def _schedule(self, params: list[float | None], addr: Address) -> int:
        index, value, t_s = (math.nan if p is None else p for p in params[:3])  # param3 NaN = now
        try:
            if not (math.isfinite(index) and index == int(index)):
                raise ParamError(f"MAV_CMD_USER_1 param1 must be a parameter index, got {index}")
            name = self.session.params.name_at(int(index))
            self.session.schedule(name, value, t_s)
        except ParamError as exc:
            self.link.send_statustext(f"schedule denied: {exc}", to=addr)
            return mavlink2.MAV_RESULT_DENIED
        return mavlink2.MAV_RESULT_ACCEPTED

    def release_stale_pause(self, now_s: float) -> None:
        """Resume a pause whose owner stopped heartbeating (:mod:`simulator.pause_lease`)."""
        lease = self.pause
        if lease.owner is None:
            return
        if not self.session.paused:
            lease.release()
        elif lease.expired(now_s):
            owner = lease.owner
            lease.release()
            self.session.set_paused(False)
            self.link.send_statustext(
                f"sim resumed: {owner[0]}/{owner[1]} paused it, silent {lease.lease_s:g} s",
                mavlink2.MAV_SEVERITY_NOTICE,
            )
