"""What the live view shows of each vehicle, built from its MAVLink telemetry: pure (no sockets,
no clock reading: the receive wall time is passed in), so it is tested with hand-made messages.

:class:`VehicleTelemetry` keeps one **row** per LOCAL_POSITION_NED (fields :data:`ROW_FIELDS`,
units and frames in the names: local NED [m], [m/s], attitude [rad] from ATTITUDE, the latest
POSITION_TARGET_LOCAL_NED x_d(t1) / v_1 and NAMED_VALUE_FLOAT ``ATT_ERR`` of the autopilot,
ACTUATOR_OUTPUT_STATUS rotor speeds [rad/s]), the vehicle's STATUSTEXTs, and **events** for the
time axis: a change of mode or of the armed state, a simulator text (``failure injected: ...``,
``gust at t = ...``, a failed scheduled change), an autopilot text of severity WARNING or worse
(failsafes), and a change of the simulated mass (the simulator's ``TRUE_MASS``). Time is the
vehicle's clock (``time_boot_ms``: simulated time in lockstep); ``rx_wall_s`` is when the
telemetry reached this tool (seconds since the epoch), from which the page computes its lag.

:class:`ViewState` holds the vehicles of a view under one lock, and gives a client what is new
since its :class:`Cursor` (:meth:`ViewState.update`), waiting for news with a timeout.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass, field

from sitl_common.px4 import mode_name

ROW_FIELDS = (
    "t_s",  # vehicle time [s] (LOCAL_POSITION_NED.time_boot_ms)
    "rx_wall_s",  # when it reached the view [s since the epoch]
    "x_m",
    "y_m",
    "z_m",  # position, local NED
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",  # velocity, local NED
    "xd_m",
    "yd_m",
    "zd_m",  # the asked point x_d(t1), local NED (None while no control step flies)
    "roll_rad",
    "pitch_rad",
    "yaw_rad",  # ATTITUDE (ZYX Euler angles of body FRD -> NED)
    "pos_err_m",  # |x - x_d(t1)|
    "vel_err_m_s",  # |v - v_1|
    "att_err_rad",  # ATT_ERR: angle of R^T R_d
    "m1_rad_s",
    "m2_rad_s",
    "m3_rad_s",
    "m4_rad_s",  # commanded rotor speeds (paper numbering); None with the ideal wrench
)
N_MOTORS = 4
HISTORY_ROWS = 6000  # per vehicle: 120 s at the 50 Hz default stream
MAX_EVENTS = 500
MAX_TEXTS = 200
TARGET_STALE_S = 0.5  # a POSITION_TARGET older than this (vehicle time) is not the asked point now
LINK_LOST_S = 3.0  # no autopilot HEARTBEAT for this long [s wall]: the link is lost
SIM_SILENT_S = 3.0  # no simulator HEARTBEAT for this long [s wall]: NO SIM
WARNING = 4  # MAV_SEVERITY_WARNING: autopilot texts this severe or worse are events
AUTOPILOT_COMP, SIM_COMP = 1, 25
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_STATE_STANDBY = 3
MASS_CHANGE_KG = 1e-3
CHUNK_CHARS = 50  # STATUSTEXT.text: a chunk this long may have more after it
MAX_TEXT_CHARS = 500
TEXT_WAIT_S = 0.2  # vehicle time to wait for a text's next chunk  # a TRUE_MASS step larger than this is an event


def _finite(v) -> float | None:
    """JSON has no NaN: None for a value that is not a finite number."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _norm3(a, b) -> float | None:
    if any(v is None for v in (*a, *b)):
        return None
    return math.sqrt(sum((p - q) ** 2 for p, q in zip(a, b)))


@dataclass
class Cursor:
    """How far a client has read: per system, rows, events and texts ever added."""

    rows: dict[int, int] = field(default_factory=dict)
    events: dict[int, int] = field(default_factory=dict)
    texts: dict[int, int] = field(default_factory=dict)


class VehicleTelemetry:
    """One vehicle (module docstring). Feed :meth:`note` every message of the vehicle."""

    def __init__(self, system_id: int, history_rows: int = HISTORY_ROWS):
        self.system_id = int(system_id)
        self.rows: deque[list] = deque(maxlen=history_rows)
        self.n_rows = 0  # rows ever added (the cursor's unit)
        self.events: deque[list] = deque(maxlen=MAX_EVENTS)  # [t_s, kind, text]
        self.n_events = 0
        self.texts: deque[list] = deque(maxlen=MAX_TEXTS)  # [t_s, component, severity, text]
        self.n_texts = 0
        self.t_s: float | None = None  # the vehicle's latest time [s]
        self.mode: str | None = None
        self.armed: bool | None = None
        self.ap_heartbeat_wall_s: float | None = None
        self.sim_heartbeat_wall_s: float | None = None
        self.sim_paused = False
        self.battery_pct: float | None = None
        self.battery_v: float | None = None
        self.mass_kg: float | None = None
        self.tether_n: float | None = None
        self.home_deg_m: list | None = None  # HOME_POSITION [lat deg, lon deg, alt m]: places a fleet side by side
        self._att = (None, None, None)
        self._target = None  # (t_s, (x, y, z), (vx, vy, vz))
        self._att_err: float | None = None
        self._motors: list = [None] * N_MOTORS
        self._pending_text: list | None = None  # [t_s, component, severity, id, text so far]
        self.messages = 0

    # ------------------------------------------------------------------ input
    def note(self, msg, wall_s: float) -> None:
        """One decoded pymavlink message of this vehicle (any component), received at ``wall_s``."""
        comp = msg.get_srcComponent()
        kind = msg.get_type()
        self.messages += 1
        if comp == AUTOPILOT_COMP:
            handler = self._AUTOPILOT.get(kind)
            if handler is not None:
                handler(self, msg, wall_s)
        elif comp == SIM_COMP:
            if kind == "HEARTBEAT":
                self.sim_heartbeat_wall_s = wall_s
                self.sim_paused = int(msg.system_status) == MAV_STATE_STANDBY
            elif kind == "NAMED_VALUE_FLOAT":
                self._sim_value(str(msg.name).rstrip("\x00"), msg.value)
            elif kind == "STATUSTEXT":
                self._chunk(msg, comp)

    def _position(self, msg, wall_s: float) -> None:
        t = msg.time_boot_ms * 1e-3
        if self._pending_text is not None and (
            self._pending_text[0] is None or t - self._pending_text[0] > TEXT_WAIT_S
        ):
            self._flush_text()  # its last chunk was lost: show what came
        self.t_s = t
        pos = (_finite(msg.x), _finite(msg.y), _finite(msg.z))
        vel = (_finite(msg.vx), _finite(msg.vy), _finite(msg.vz))
        target = self._target
        if target is not None and abs(t - target[0]) > TARGET_STALE_S:
            target = None
        xd = target[1] if target else (None, None, None)
        vd = target[2] if target else (None, None, None)
        row = [t, wall_s, *pos, *vel, *xd, *self._att, _norm3(pos, xd), _norm3(vel, vd), self._att_err, *self._motors]
        self.rows.append(row)
        self.n_rows += 1

    def _attitude(self, msg, wall_s: float) -> None:
        self._att = (_finite(msg.roll), _finite(msg.pitch), _finite(msg.yaw))

    def _target_msg(self, msg, wall_s: float) -> None:
        self._target = (
            msg.time_boot_ms * 1e-3,
            (_finite(msg.x), _finite(msg.y), _finite(msg.z)),
            (_finite(msg.vx), _finite(msg.vy), _finite(msg.vz)),
        )

    def _named(self, msg, wall_s: float) -> None:
        if str(msg.name).rstrip("\x00") == "ATT_ERR":
            self._att_err = _finite(msg.value)

    def _actuators(self, msg, wall_s: float) -> None:
        active = int(msg.active)
        self._motors = [_finite(msg.actuator[i]) if active >> i & 1 else None for i in range(N_MOTORS)]

    def _heartbeat(self, msg, wall_s: float) -> None:
        self.ap_heartbeat_wall_s = wall_s
        mode = mode_name(int(msg.custom_mode))
        armed = bool(int(msg.base_mode) & MAV_MODE_FLAG_SAFETY_ARMED)
        if self.mode is not None and mode != self.mode:
            self._event("mode", f"mode {mode}")
        if self.armed is not None and armed != self.armed:
            self._event("armed", "armed" if armed else "disarmed")
        self.mode, self.armed = mode, armed

    def _sys_status(self, msg, wall_s: float) -> None:
        pct = int(msg.battery_remaining)
        self.battery_pct = None if pct < 0 else float(pct)
        mv = int(msg.voltage_battery)
        self.battery_v = None if mv in (0, 0xFFFF) else mv * 1e-3

    def _home(self, msg, wall_s: float) -> None:
        self.home_deg_m = [msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3]

    def _statustext(self, msg, wall_s: float) -> None:
        self._chunk(msg, AUTOPILOT_COMP)

    _AUTOPILOT = {
        "LOCAL_POSITION_NED": _position,
        "ATTITUDE": _attitude,
        "POSITION_TARGET_LOCAL_NED": _target_msg,
        "NAMED_VALUE_FLOAT": _named,
        "ACTUATOR_OUTPUT_STATUS": _actuators,
        "HEARTBEAT": _heartbeat,
        "SYS_STATUS": _sys_status,
        "STATUSTEXT": _statustext,
        "HOME_POSITION": _home,
    }

    def _sim_value(self, name: str, value) -> None:
        v = _finite(value)
        if name == "TRUE_MASS" and v is not None:
            if self.mass_kg is not None and abs(v - self.mass_kg) > MASS_CHANGE_KG:
                self._event("mass", f"mass {self.mass_kg:g} -> {v:g} kg")
            self.mass_kg = v
        elif name == "TETHER_N":
            self.tether_n = v

    def _chunk(self, msg, comp: int) -> None:
        """A STATUSTEXT chunk: a text longer than one message comes as 50-character chunks of one
        ``id`` (MAVLink 2); it is kept back until its last (shorter) chunk, so the page gets it whole."""
        chunk = str(msg.text).rstrip("\x00")
        sid = int(getattr(msg, "id", 0) or 0)
        pending = self._pending_text
        if pending is not None and (pending[1], pending[3]) == (comp, sid) and sid:
            pending[4] += chunk
        else:
            self._flush_text()
            pending = self._pending_text = [self.t_s, comp, int(msg.severity), sid, chunk]
        if not sid or len(chunk) < CHUNK_CHARS or len(pending[4]) >= MAX_TEXT_CHARS:
            self._flush_text()

    def _flush_text(self) -> None:
        pending, self._pending_text = self._pending_text, None
        if pending is None:
            return
        t_s, comp, severity, _sid, text = pending
        self.texts.append([t_s, comp, severity, text])
        self.n_texts += 1
        if comp == SIM_COMP:
            self._event("sim", text, t_s)
        elif severity <= WARNING and not text.startswith(("gcs link", "api link")):
            self._event("autopilot", text, t_s)

    def _event(self, kind: str, text: str, t_s: float | None = None) -> None:
        self.events.append([self.t_s if t_s is None else t_s, kind, text])
        self.n_events += 1

    # ------------------------------------------------------------------ output
    def status(self, wall_s: float) -> dict:
        """Mode, armed, battery, link and simulator state now (``wall_s``: now, seconds since the epoch)."""
        hb = self.ap_heartbeat_wall_s
        sim = self.sim_heartbeat_wall_s
        if sim is None:
            sim_state = "?"
        elif wall_s - sim > SIM_SILENT_S:
            sim_state = "NO SIM"
        else:
            sim_state = "PAUSED" if self.sim_paused else "running"
        return {
            "system": self.system_id,
            "t_s": self.t_s,
            "mode": self.mode,
            "armed": self.armed,
            "battery_pct": self.battery_pct,
            "battery_v": self.battery_v,
            "link": "?" if hb is None else ("LOST" if wall_s - hb > LINK_LOST_S else "OK"),
            "heartbeat_age_s": None if hb is None else max(0.0, wall_s - hb),
            "sim": sim_state,
            "mass_kg": self.mass_kg,
            "tether_n": self.tether_n,
            "home": self.home_deg_m,
        }

    def since(self, n_rows: int, n_events: int, n_texts: int) -> tuple[list, list, list]:
        """Rows, events and texts added after the counts given (what the deques still hold)."""
        return (
            _tail(self.rows, self.n_rows, n_rows),
            _tail(self.events, self.n_events, n_events),
            _tail(self.texts, self.n_texts, n_texts),
        )


def _tail(items: deque, total: int, seen: int) -> list:
    new = total - seen
    if new <= 0:
        return []
    if new >= len(items):
        return list(items)
    return list(items)[-new:]


class ViewState:
    """The vehicles of one view (module docstring); every method is thread-safe."""

    def __init__(self, history_rows: int = HISTORY_ROWS):
        self.vehicles: dict[int, VehicleTelemetry] = {}
        self._history_rows = history_rows
        self._cond = threading.Condition()
        self.version = 0  # bumped at every row

    def vehicle(self, system_id: int) -> VehicleTelemetry:
        with self._cond:
            v = self.vehicles.get(system_id)
            if v is None:
                v = self.vehicles[system_id] = VehicleTelemetry(system_id, self._history_rows)
            return v

    def note(self, msg, wall_s: float, system_ids=None) -> None:
        """A message from the link (``system_ids``: the systems this view shows; others ignored)."""
        sysid = msg.get_srcSystem()
        if system_ids is not None and sysid not in system_ids:
            return
        with self._cond:
            v = self.vehicles.get(sysid)
            if v is None:
                v = self.vehicles[sysid] = VehicleTelemetry(sysid, self._history_rows)
            rows = v.n_rows
            v.note(msg, wall_s)
            if v.n_rows != rows or msg.get_type() in ("STATUSTEXT", "HEARTBEAT"):
                self.version += 1
                self._cond.notify_all()

    def update(self, cursor: Cursor, wall_s: float) -> dict:
        """What is new for ``cursor`` (advanced in place), with every vehicle's status."""
        with self._cond:
            out = {}
            for sysid, v in sorted(self.vehicles.items()):
                rows, events, texts = v.since(
                    cursor.rows.get(sysid, 0), cursor.events.get(sysid, 0), cursor.texts.get(sysid, 0)
                )
                cursor.rows[sysid], cursor.events[sysid], cursor.texts[sysid] = v.n_rows, v.n_events, v.n_texts
                out[str(sysid)] = {"status": v.status(wall_s), "rows": rows, "events": events, "texts": texts}
            return {"wall_s": wall_s, "vehicles": out}

    def wait(self, version: int, timeout_s: float) -> int:
        """Until the state changed after ``version`` or ``timeout_s`` passed; the version now."""
        with self._cond:
            if self.version == version:
                self._cond.wait(timeout_s)
            return self.version


__all__ = ["ROW_FIELDS", "Cursor", "VehicleTelemetry", "ViewState"]
