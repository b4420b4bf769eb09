"""What a ground station asks of the vehicle over a :class:`~gcs_tools.link.transport.Transport`:
commands with their COMMAND_ACK, the parameter protocol, modes, setpoints and uploads."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence

from gcs_tools.link.transport import (
    ACK_TIMEOUT_S,
    FORCE_ARM,
    MAV_CMD_USER_1,
    RESULT_NAMES,
    RETRIES,
    CommandFailed,
    LinkError,
    decode_param,
    encode_int_param,
    mavlink2,
)
from sitl_common.px4 import is_int_param_type


class VehicleOperations:
    """Mixed into :class:`gcs_tools.link.GcsLink` (needs the transport's ``mav``, ``_send``,
    ``recv``, ``pump``, ``wait_for``, ``statustexts``, ``clock``)."""

    def command_long(
        self,
        command: int,
        params: Sequence[float] = (),
        *,
        target: tuple[int, int] | None = None,
        timeout_s: float = ACK_TIMEOUT_S,
        retries: int = RETRIES,
        check: bool = True,
    ) -> int:
        """COMMAND_LONG, resent up to ``retries`` times; returns the MAV_RESULT.

        Raises LinkError when no COMMAND_ACK comes, CommandFailed (with the autopilot's
        STATUSTEXT reason) when ``check`` and the result is not ACCEPTED.
        """
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        target = target or self.autopilot

        def send(attempt: int) -> None:
            self._send(self.mav.command_long_encode(target[0], target[1], command, attempt, *p[:7]))

        return self._command(send, command, target, timeout_s, retries, check)

    def command_int(
        self,
        command: int,
        frame: int,
        params: Sequence[float] = (),
        x: int = 0,
        y: int = 0,
        z: float = 0.0,
        *,
        target: tuple[int, int] | None = None,
        timeout_s: float = ACK_TIMEOUT_S,
        retries: int = RETRIES,
        check: bool = True,
    ) -> int:
        """COMMAND_INT (``params`` = param1..4, ``x``/``y`` int32 such as lat/lon [degE7], ``z``),
        with the COMMAND_ACK handling of :meth:`command_long`; returns the MAV_RESULT."""
        p = [float(v) for v in params] + [0.0] * (4 - len(params))
        target = target or self.autopilot

        def send(attempt: int) -> None:
            self._send(
                self.mav.command_int_encode(
                    target[0], target[1], frame, command, 0, 0, *p[:4], int(x), int(y), float(z)
                )
            )

        return self._command(send, command, target, timeout_s, retries, check)

    def _command(self, send, command: int, target, timeout_s: float, retries: int, check: bool) -> int:
        name = mavlink2.enums["MAV_CMD"][command].name if command in mavlink2.enums["MAV_CMD"] else str(command)
        texts0 = len(self.statustexts)
        for attempt in range(retries + 1):
            send(attempt)
            deadline = self.clock() + timeout_s
            while True:
                remaining = deadline - self.clock()
                if remaining <= 0:
                    break
                msg = self.recv(min(remaining, 0.05))
                if (
                    msg is None
                    or msg.get_type() != "COMMAND_ACK"
                    or msg.command != command
                    or (msg.get_srcSystem(), msg.get_srcComponent()) != target
                ):
                    continue
                if msg.result == mavlink2.MAV_RESULT_IN_PROGRESS:
                    deadline = self.clock() + timeout_s
                    continue
                result = int(msg.result)
                if check and result != mavlink2.MAV_RESULT_ACCEPTED:
                    self.pump(0.05)  # the reason follows the ACK as a STATUSTEXT
                    why = self.recent_statustext(texts0)
                    raise CommandFailed(
                        f"{name} {RESULT_NAMES.get(result, result)}" + (f": {why}" if why else ""), result
                    )
                return result
        raise LinkError(
            f"{name}: no COMMAND_ACK from {target[0]}/{target[1]} after {retries + 1} tries ({timeout_s:g} s each)"
        )

    def arm(self, force: bool = False) -> None:
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, FORCE_ARM if force else 0))

    def disarm(self, force: bool = False) -> None:
        self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (0, FORCE_ARM if force else 0))

    def set_mode(self, main: int, sub: int = 0) -> None:
        """MAV_CMD_DO_SET_MODE with PX4's main/sub mode (base mode: custom mode enabled)."""
        self.command_long(mavlink2.MAV_CMD_DO_SET_MODE, (mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub))

    def takeoff(self, altitude_m: float) -> None:
        self.command_long(mavlink2.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, math.nan, math.nan, altitude_m))

    def set_message_interval(self, msg_id: int, rate_hz: float) -> None:
        """Stream ``msg_id`` at ``rate_hz`` (<= 0: off) on the autopilot's clock."""
        interval = -1.0 if rate_hz <= 0 else 1e6 / rate_hz
        self.command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, interval))

    def pause_simulator(self, paused: bool, **kw) -> int:
        """MAV_CMD_DO_PAUSE_CONTINUE to the simulator (component 25), routed by the autopilot."""
        return self.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, (0 if paused else 1,), target=self.simulator, **kw)

    def schedule_sim_change(self, index: int, value: float, t_s: float) -> None:
        """The simulator's MAV_CMD_USER_1: SIM_* parameter ``index`` = value at simulated time t_s."""
        self.command_long(MAV_CMD_USER_1, (index, value, t_s), target=self.simulator)

    # ------------------------------------------------------------------ parameters
    def _wait_param(self, name: str, target: tuple[int, int], timeout_s: float):
        def match(m):
            return (
                m.get_type() == "PARAM_VALUE"
                and (m.get_srcSystem(), m.get_srcComponent()) == target
                and str(m.param_id).rstrip("\x00") == name
            )

        try:
            return self.wait_for(match, timeout_s, f"PARAM_VALUE {name}")
        except LinkError:
            return None

    def param_get(
        self,
        name: str,
        *,
        target: tuple[int, int] | None = None,
        timeout_s: float = ACK_TIMEOUT_S,
        retries: int = RETRIES,
    ) -> float:
        """The value of parameter ``name`` on ``target``; LinkError when it never answers."""
        name = name.upper()
        target = target or self.autopilot
        texts0 = len(self.statustexts)
        for _ in range(retries + 1):
            self._send(self.mav.param_request_read_encode(target[0], target[1], name.encode(), -1))
            msg = self._wait_param(name, target, timeout_s)
            if msg is not None:
                return decode_param(msg.param_value, msg.param_type)
        why = self.recent_statustext(texts0)
        raise LinkError(f"parameter {name} on {target[0]}/{target[1]}: no answer" + (f" ({why})" if why else ""))

    def param_set(
        self,
        name: str,
        value: float,
        *,
        target: tuple[int, int] | None = None,
        is_int: bool | None = None,
        timeout_s: float = ACK_TIMEOUT_S,
        retries: int = RETRIES,
    ) -> float:
        """Set ``name`` = ``value`` on ``target`` and return the value now in force.

        ``is_int`` None: asks the component for the parameter's type first. Raises LinkError when
        the component never answers, or rejected the value (the reason from its STATUSTEXT).
        """
        name = name.upper()
        target = target or self.autopilot
        if is_int is None:
            is_int = False
            if target == self.autopilot:
                self._send(self.mav.param_request_read_encode(target[0], target[1], name.encode(), -1))
                msg = self._wait_param(name, target, timeout_s * 2)
                if msg is None:
                    raise LinkError(
                        f"parameter {name} on {target[0]}/{target[1]}: unknown or no answer"
                        + (f" ({self.recent_statustext()})" if self.statustexts else "")
                    )
                is_int = is_int_param_type(msg.param_type)
        if is_int:
            if float(value) != int(value):
                raise LinkError(f"parameter {name} is an integer, got {value}")
            raw, ptype = encode_int_param(int(value)), mavlink2.MAV_PARAM_TYPE_INT32
        else:
            raw, ptype = float(value), mavlink2.MAV_PARAM_TYPE_REAL32
        texts0 = len(self.statustexts)
        for _ in range(retries + 1):
            self._send(self.mav.param_set_encode(target[0], target[1], name.encode(), raw, ptype))
            msg = self._wait_param(name, target, timeout_s)
            if msg is None:
                continue
            got = decode_param(msg.param_value, msg.param_type)
            want = float(int(value)) if is_int else float(value)
            if got == want or abs(got - want) <= 1e-6 * max(1.0, abs(want)):
                return got
            self.pump(0.05)
            why = self.recent_statustext(texts0)
            raise LinkError(f"parameter {name} = {value:g} rejected (still {got:g})" + (f": {why}" if why else ""))
        raise LinkError(f"parameter {name} on {target[0]}/{target[1]}: no answer to PARAM_SET")

    # ------------------------------------------------------------------ offboard
    def setpoint_msg(
        self,
        time_boot_ms: int,
        position_ned_m,
        velocity_ned_m_s=None,
        acceleration_ned_m_s2=None,
        yaw_rad: float = 0.0,
        target: tuple[int, int] | None = None,
    ):
        """One SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED); missing vectors are ignored in type_mask."""
        target = target or self.autopilot
        mask = mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
        v = velocity_ned_m_s if velocity_ned_m_s is not None else (0.0, 0.0, 0.0)
        a = acceleration_ned_m_s2 if acceleration_ned_m_s2 is not None else (0.0, 0.0, 0.0)
        if velocity_ned_m_s is None:
            mask |= (
                mavlink2.POSITION_TARGET_TYPEMASK_VX_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_VY_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_VZ_IGNORE
            )
        if acceleration_ned_m_s2 is None:
            mask |= (
                mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE
                | mavlink2.POSITION_TARGET_TYPEMASK_AZ_IGNORE
            )
        p = position_ned_m
        return self.mav.set_position_target_local_ned_encode(
            int(time_boot_ms) & 0xFFFFFFFF,
            target[0],
            target[1],
            mavlink2.MAV_FRAME_LOCAL_NED,
            mask,
            float(p[0]),
            float(p[1]),
            float(p[2]),
            float(v[0]),
            float(v[1]),
            float(v[2]),
            float(a[0]),
            float(a[1]),
            float(a[2]),
            float(yaw_rad),
            0.0,
        )

    def send_setpoint(self, *args, **kwargs) -> None:
        self._send(self.setpoint_msg(*args, **kwargs))

    def ping(self, timeout_s: float = 1.0) -> bool:
        """PING the autopilot and wait for its answer: True when everything sent before was read."""
        self._ping_seq = (self._ping_seq + 1) & 0xFFFFFFFF
        seq = self._ping_seq
        self._send(self.mav.ping_encode(int(self.clock() * 1e6), seq, 0, 0))
        try:
            self.wait_for(
                lambda m: (
                    m.get_type() == "PING"
                    and m.seq == seq
                    and m.target_system == self.mav.srcSystem
                    and m.get_srcSystem() == self.system_id  # a link may hear several vehicles answer
                ),
                timeout_s,
                "PING answer",
            )
            return True
        except LinkError:
            return False

    def send_setpoints(
        self, msgs: Iterable, *, per_datagram: int = 16, chunk: int = 512, progress: Callable[[int], None] | None = None
    ) -> int:
        """Send many setpoints quickly and losslessly (see the module docstring); returns the count.

        On a UDP link ``per_datagram`` messages share a datagram; after every ``chunk`` messages a
        PING round trip waits until the autopilot has read them. LinkError if it stops answering.
        """
        packed = hasattr(self.conn, "port") and self.url.startswith("udp")
        self._sign_clock()  # packed here, not by _send
        batch: list[bytes] = []
        sent = 0
        lost_pings = 0

        def flush():
            if batch:
                if packed:
                    self.send_raw(b"".join(batch))
                else:
                    for b in batch:
                        self.send_raw(b)
                batch.clear()

        for msg in msgs:
            buf = msg.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) & 0xFF
            if self.tlog is not None:
                self.tlog.write(buf)
            batch.append(buf)
            sent += 1
            if len(batch) >= per_datagram:
                flush()
            if sent % chunk == 0:
                flush()
                if not self.ping():
                    lost_pings += 1
                    if lost_pings >= 3:
                        raise LinkError(f"upload: the autopilot stopped answering PING after {sent} setpoints")
                if progress is not None:
                    progress(sent)
        flush()
        if not self.ping(2.0):
            raise LinkError(f"upload: no PING answer after the last of {sent} setpoints")
        if progress is not None:
            progress(sent)
        return sent
