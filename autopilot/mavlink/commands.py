"""COMMAND_LONG / COMMAND_INT and the other requests a ground station makes of the vehicle
(SET_MODE, SET_POSITION_TARGET_LOCAL_NED, its HEARTBEAT), turned into calls of the commander.

Every command addressed to us gets exactly one COMMAND_ACK (MAV_RESULT of the commander's
decision, target fields set to the sender); a decision with a reason also gets a STATUSTEXT.
Unused parameters arrive as NaN (MAVSDK): NaN means "unset". A command nobody in the system
handles is UNSUPPORTED, also when broadcast, except the simulator component's own, which it
answers itself. Before any handler runs, a parameter that is +-inf or beyond +-2^31 makes the
command DENIED with the reason (:mod:`sitl_common.command_params`). A handler that raises is
answered FAILED with a fixed reason ("internal error"); the exception goes to stderr and the
node's ``handler_errors`` count (``node.handler_error``), never to the network.
"""

from __future__ import annotations

from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink import modes, nav_commands
from autopilot.mavlink.position_target import SetpointFields, decode_setpoint
from autopilot.mavlink.service_port import HandlerLink, NodePort
from autopilot.mavlink.standard_modes import StandardModes
from autopilot.ports import CommandPort, MissionPort, ParameterPort, Sender
from autopilot.vehicle.attitude_offboard import AttitudeFields
from autopilot.vehicle.decisions import Decision, Outcome
from autopilot.vehicle.offboard import SetpointError
from sitl_common.command_params import command_params, param_problem
from sitl_common.px4 import FORCE_ARM_MAGIC
from sitl_common.rotation import yaw_of
from sitl_common.sim_commands import SIM_COMMANDS


class CommandHost(CommandPort, MissionPort, ParameterPort, Protocol):
    """What the command service asks of the autopilot: commands (the navigation commands' mission
    ones too), and PREFLIGHT_STORAGE."""


class Commands:
    """Args: ``host`` (the autopilot: :class:`CommandHost`), ``node`` (:class:`NodePort`)."""

    def __init__(self, host: CommandHost, node: NodePort):
        self.host = host
        self.node = node
        self.rejected_setpoints = 0  # SET_POSITION_TARGET_LOCAL_NED that did not decode
        self._link: HandlerLink | None = None  # the link (a ground link's reply view) of the command being handled
        self.msg = None  # the command being handled (its frame, for the navigation commands)
        self.table = {
            mavlink2.MAV_CMD_COMPONENT_ARM_DISARM: self._arm,
            mavlink2.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mavlink2.MAV_CMD_NAV_LAND: self._land,
            mavlink2.MAV_CMD_DO_SET_MODE: self._set_mode,
            mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: self._message_interval,
            mavlink2.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._capabilities,
            mavlink2.MAV_CMD_PREFLIGHT_STORAGE: self._storage,
            **nav_commands.table(self),
        }
        # commands answered by a service of their own (its ACKs too): command -> handler(msg, link)
        self.relays: dict = {}
        self.standard_modes = StandardModes(self)  # PROTOCOL_VERSION, DO_SET_STANDARD_MODE, AVAILABLE_MODES
        self.table.update(self.standard_modes.handlers())

    # ------------------------------------------------------------------ messages
    def on_command(self, msg, link: HandlerLink) -> None:
        if msg.target_component == 0 and msg.command not in self.table and msg.command in SIM_COMMANDS:
            return  # a broadcast the simulator component answers (it was forwarded)
        self._link = link  # the link (or reply view) the command came on: per-link requests use it
        node = self.node
        relay = self.relays.get(msg.command)
        if relay is not None:
            try:
                relay(msg, link)
            except Exception as exc:  # as any handler's: the exception to stderr only
                node.handler_error(f"command {msg.command}", exc)
            return
        try:
            decision, after = self._decide(msg)
        except Exception as exc:  # a handler bug: one ACK all the same, the exception to stderr only
            node.handler_error(f"command {msg.command}", exc)
            decision, after = Decision(Outcome.FAILED, f"command {msg.command} failed: internal error"), None
        node.send_msg(
            node.mav.command_ack_encode(
                msg.command, modes.MAV_RESULT[decision.outcome], 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            ),
            link,
        )
        if decision.reason:
            node.statustext(decision.reason, mavlink2.MAV_SEVERITY_WARNING, link)
        if after is not None and decision.accepted:
            for frame in after:
                node.send_frame(frame, link)

    def _decide(self, msg) -> tuple[Decision, tuple | None]:
        handler = self.table.get(msg.command)
        if handler is None:
            return Decision(Outcome.UNSUPPORTED), None
        params = command_params(msg, msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_COMMAND_INT)
        problem = param_problem(params)
        if problem is not None:
            return Decision(Outcome.DENIED, f"command {msg.command} denied: {problem}"), None
        self.msg = msg
        return handler(params)

    def on_heartbeat(self, msg, link: HandlerLink) -> None:
        self.host.on_peer_heartbeat((msg.get_srcSystem(), msg.get_srcComponent()), self.node.wall_s())
        # the GCS-loss failsafe counts only ground stations: MAV_TYPE_GCS heartbeats from a peer
        # of a ground link (with a signing key the link adopts only signed heartbeats); a
        # companion's or a stranger's heartbeats must not hide the loss of the operator
        if link.gcs_side and msg.type == mavlink2.MAV_TYPE_GCS and link.is_peer:
            self.host.on_gcs_heartbeat(self.node.wall_s())

    def on_set_mode(self, msg, link: HandlerLink) -> None:
        if msg.target_system != self.node.system_id:
            return
        cm = int(msg.custom_mode)
        d = self._mode(cm >> 16 & 0xFF, cm >> 24 & 0xFF, (msg.get_srcSystem(), msg.get_srcComponent()))
        if d.reason:
            self.node.statustext(d.reason, link=link)

    def on_setpoint(self, msg, link: HandlerLink) -> None:
        """SET_POSITION_TARGET_LOCAL_NED, decoded here into the vehicle's LOCAL NED setpoint
        (:mod:`autopilot.mavlink.position_target`, the body and offset frames from the pose
        flown on); a setpoint that does not decode, or that the vehicle refuses, gets a STATUSTEXT."""
        st = self.host.state
        try:
            sp = decode_setpoint(
                SetpointFields.of(msg),
                None if st is None else st.position_ned_m,
                None if st is None else yaw_of(st.q_wxyz),
            )
        except SetpointError as exc:
            self.rejected_setpoints += 1
            self.node.statustext(str(exc), link=link)
            return
        d = self.host.on_setpoint(sp, self.node.wall_s(), sender=(msg.get_srcSystem(), msg.get_srcComponent()))
        if d.reason:
            self.node.statustext(d.reason, link=link)

    def on_attitude_target(self, msg, link: HandlerLink) -> None:
        """SET_ATTITUDE_TARGET (attitude or rate offboard); a refusal gets a STATUSTEXT."""
        if msg.target_system not in (0, self.node.system_id):
            return
        f = AttitudeFields(
            msg.type_mask, tuple(msg.q), msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate, msg.thrust,
            tuple(getattr(msg, "thrust_body", (0.0, 0.0, 0.0))),
        )  # fmt: skip
        d = self.host.on_attitude_target(f, self.node.wall_s())
        if d.reason:
            self.node.statustext(d.reason, link=link)

    # ------------------------------------------------------------------ commands
    def _sender(self) -> Sender | None:
        """(sysid, compid) of the command being handled."""
        return None if self.msg is None else (self.msg.get_srcSystem(), self.msg.get_srcComponent())

    def _mode(self, main: int, sub: int, sender: Sender | None = None) -> Decision:
        mode = modes.requested_mode(main, sub)
        if isinstance(mode, Decision):
            return mode
        return self.host.set_mode(self.node.wall_s(), mode, sender)

    def _arm(self, p):
        force = p[1] is not None and int(p[1]) == FORCE_ARM_MAGIC
        if p[0] is not None and p[0] >= 0.5:
            return self.host.arm(self.node.wall_s(), force, self._sender()), None
        d = self.host.disarm(force)
        if not d.accepted and not force:
            d = Decision(d.outcome, f"{d.reason} (param2={FORCE_ARM_MAGIC})")
        return d, None

    def _takeoff(self, p):
        return self.host.takeoff(p[6]), None

    def _land(self, p):
        return self.host.land(), None

    def _set_mode(self, p):
        base = int(p[0] or 0)
        if not base & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return Decision(Outcome.DENIED, "set mode denied: only custom (PX4) modes, set base mode bit 1"), None
        return self._mode(int(p[1] or 0), int(p[2] or 0), self._sender()), None

    def _message_interval(self, p):
        if p[0] is None:
            return Decision(Outcome.DENIED, "SET_MESSAGE_INTERVAL: param1 (message id) missing"), None
        mid = int(p[0])
        streams = (self._link and self._link.streams) or self.node.streams  # per ground link
        if not streams.set_interval(mid, p[1], self.host.now_s):
            return Decision(Outcome.DENIED, f"SET_MESSAGE_INTERVAL: message {mid} is not streamed here"), None
        if streams.clamps(p[1]):
            # faster than the control steps that produce telemetry: served at every step instead
            return Decision(
                Outcome.ACCEPTED,
                f"SET_MESSAGE_INTERVAL: message {mid} limited to {1e6 * streams.floor_s:.0f} us (the control rate)",
            ), None
        return Decision(Outcome.ACCEPTED), None

    def _request_message(self, p):
        mid = -1 if p[0] is None else int(p[0])
        if mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
            self.node.request_heartbeat()
            return Decision(Outcome.ACCEPTED), ()
        with_params = self.standard_modes.request(mid, p)
        if with_params is not None:
            return with_params
        msgs = self.node.build(mid)
        if msgs is None:
            return Decision(Outcome.UNSUPPORTED), None
        if not msgs:
            return Decision(Outcome.TEMPORARILY_REJECTED, f"message {mid} not available yet"), None
        return Decision(Outcome.ACCEPTED), msgs

    def _capabilities(self, p):
        return Decision(Outcome.ACCEPTED), self.node.build(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION)

    def _storage(self, p):
        return self.host.storage(int(p[0] or 0)), None
