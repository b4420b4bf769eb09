"""Offboard setpoints: decoded NED setpoints (:class:`Setpoint`) -> the trajectory the flight
stack follows. Pure: no sockets, no clocks (times are arguments).

Two uses, told apart by the setpoint's ``time_boot_ms`` against the autopilot's clock ``now``
(simulated time in lockstep):

* **live stream** (``time_boot_ms <= now``, e.g. 0 or the past): the setpoint
  applies on arrival. It becomes a short trajectory extrapolated from it with its own velocity and
  acceleration over ``horizon_s`` (the stream-loss timeout), so the paper law's nearest-point
  search (eq. 9) has a path with feed-forward. Velocity- or acceleration-only setpoints start the
  path at the vehicle's current position (and, for acceleration-only, its velocity).
* **upload** (``now < time_boot_ms <= now + upload horizon``, at least 1 ms ahead): the setpoint is
  appended, in time order, to the upload trajectory, executed in the autopilot's time. Upload
  samples must be LOCAL_NED with a position; a time not after the previous sample is rejected,
  and so is a sample whose implied speed or acceleration is beyond ``COM_OF_UPL_V`` /
  ``COM_OF_UPL_A`` (:mod:`autopilot.vehicle.upload_limits`).
  A live setpoint clears the upload (the newest source wins); so do :meth:`OffboardInput.clear_upload`
  (disarm, landing, a simulator restart) and the end of the upload once the clock passes it.
* **beyond the upload horizon** (``time_boot_ms > now + upload horizon``): from the sender of the
  upload in progress, rejected with the reason; from anyone else live (a clock of its own: MAVSDK
  stamps with the machine's uptime and enters OFFBOARD right after its first setpoint, PX4
  ignores the stamp), said once per sender (:attr:`OffboardInput.events`) and silence.
* **offset-clock streamers** (the guard on the rule above): MAVSDK stamps its setpoints with
  its own uptime [ms], so depending on start order a live 20 Hz stream can look future-stamped
  by a constant offset. Per sender (sysid, compid), the future-stamped setpoints are compared
  with the autopilot clock: once the clock has advanced by d_clock >= STREAM_TEST_PERIODS
  control periods since the sender's reference setpoint (an earlier future-stamped one, no more
  than the stream-loss timeout of wall time ago), and the stamps advanced by d_stamp with
  |d_stamp - d_clock| < d_clock / 2 + 1 period, the sender is a live streamer: its setpoints
  are live from then on (until it is silent for the stream-loss timeout, COM_OF_LOSS_T), the
  upload it started is discarded, and :attr:`OffboardInput.events` says so (a STATUSTEXT).
  Otherwise the newest setpoint becomes the reference. An upload burst stays an upload: its
  stamps advance much faster than the clock, or the clock stands still (the GCS tools pause the
  simulator while uploading: d_clock = 0 never tests). Limits: an upload sent while the clock
  runs at about the rate its stamps advance is taken for a stream (pause, or send faster); a
  stream stamped with wall time while simulated time runs at a real-time factor far from 1 is
  not recognised (for factors > 1 its stamps fall into the past, i.e. live, after a while).

* **incomplete uploads**: an upload sent sample by sample is *open* until its uploader (the
  sender of its first sample) starts it (enters OFFBOARD with it, or arms into OFFBOARD):
  nothing in SET_POSITION_TARGET_LOCAL_NED says how many samples are still to come, so only the
  uploader knows it has finished. Until then another client's OFFBOARD request is refused
  (:meth:`OffboardInput.start_refusal`), and once the uploader has been heard (HEARTBEAT) an
  open upload is discarded when its heartbeats stop for :data:`UPLOAD_ORPHAN_S` of wall time
  (:meth:`OffboardInput.orphaned`: a tool interrupted in the middle of its upload; the text is
  said as a STATUSTEXT). An uploader that never heartbeats (a bare script) keeps its upload, as
  it keeps its simulator pause. A whole upload at once (:meth:`OffboardInput.upload_batch`) is
  complete by construction.

Setpoints arrive decoded, in LOCAL NED (:class:`Setpoint`): the MAVLink side
(:mod:`autopilot.mavlink.position_target`) reads SET_POSITION_TARGET_LOCAL_NED's type_mask and
frame. Uploads, from that stream or all at once, follow one rule
(:meth:`OffboardInput.extend_upload`).

Any rejection raises :class:`SetpointError` with the reason and changes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.vehicle import upload_limits

MAX_POSITION_M = 10_000.0
MAX_VELOCITY_M_S = upload_limits.MAX_UPLOAD_SPEED_M_S  # 100 m/s
MAX_ACCEL_M_S2 = upload_limits.MAX_UPLOAD_ACCEL_M_S2  # 200 m/s^2: 10.5 m/s on a 1 m radius is 110
MAX_YAW_RATE_RAD_S = 50.0
MAX_UPLOAD_SAMPLES = 200_000
LIVE_SAMPLES = 11  # samples of an extrapolated live path over the horizon
# PX4: a stream of >= 2 Hz must exist before offboard is entered. Like PX4's check this means a
# live setpoint at most 1 / 2 Hz old: one fresh setpoint suffices (MAVSDK's offboard.start()
# follows its first set_position_ned() at once; its 20 Hz resend may not have begun).
STREAM_MIN_RATE_HZ = 2.0
UPLOAD_ORPHAN_S = 3.0  # wall time without its uploader's heartbeat that discards an open upload
STREAM_TEST_PERIODS = 5  # offset-clock test: the clock must advance this many periods (quantisation)
MAX_SENDERS = 32  # senders tracked for the offset-clock test (the least recent is forgotten)


class SetpointError(ValueError):
    """A setpoint was rejected; nothing changed. The message is the reason (for a STATUSTEXT)."""


@dataclass(frozen=True)
class Setpoint:
    """A decoded setpoint in LOCAL NED; None = not given.

    Attributes:
        position_ned_m [m], velocity_ned_m_s [m/s], acceleration_ned_m_s2 [m/s^2]: shape (3,).
        yaw_rad [rad] absolute; yaw_rate_rad_s [rad/s].
        time_boot_ms: the message's stamp [ms] (autopilot clock for uploads).
    """

    position_ned_m: np.ndarray | None
    velocity_ned_m_s: np.ndarray | None
    acceleration_ned_m_s2: np.ndarray | None
    yaw_rad: float | None
    yaw_rate_rad_s: float | None
    time_boot_ms: int
    vehicle_relative: bool = False  # given relative to the vehicle's pose (a body or offset frame): live only


@dataclass(frozen=True)
class SetpointSeries:
    """Upload samples in LOCAL NED, n of them (:meth:`OffboardInput.extend_upload`).

    Attributes:
        time_boot_ms: (n,) stamps [ms, autopilot clock]; position_ned_m: (n, 3) [m];
        velocity_ned_m_s (n, 3) [m/s], acceleration_ned_m_s2 (n, 3) [m/s^2]: None = estimated
        from the positions; yaw_rad (n,) [rad]: None = the upload's last yaw.
    """

    time_boot_ms: Any
    position_ned_m: Any
    velocity_ned_m_s: Any = None
    acceleration_ned_m_s2: Any = None
    yaw_rad: Any = None

    @classmethod
    def of(cls, sp: Setpoint) -> SetpointSeries:
        """One live-decoded setpoint as an upload sample: LOCAL_NED with a position."""
        if sp.vehicle_relative:
            raise SetpointError("upload: a setpoint relative to the vehicle (offset or body frame): use LOCAL_NED (1)")
        if sp.position_ned_m is None:
            raise SetpointError("upload: every sample needs a position")

        def one(a):
            return None if a is None else np.asarray(a, dtype=float)[None, :]

        yaw = None if sp.yaw_rad is None else np.array([sp.yaw_rad])
        return cls(np.array([sp.time_boot_ms]), one(sp.position_ned_m), one(sp.velocity_ned_m_s),
                   one(sp.acceleration_ned_m_s2), yaw)  # fmt: skip

    def checked(self) -> SetpointSeries:
        """The series as float arrays of the right shapes, every value finite and within the
        setpoint limits; SetpointError otherwise."""
        t_ms = np.asarray(self.time_boot_ms, dtype=np.int64).reshape(-1)
        n = len(t_ms)
        out: list[np.ndarray | None] = []
        for label, a, limit, required in (
            ("position", self.position_ned_m, MAX_POSITION_M, True),
            ("velocity", self.velocity_ned_m_s, MAX_VELOCITY_M_S, False),
            ("acceleration", self.acceleration_ned_m_s2, MAX_ACCEL_M_S2, False),
        ):
            if a is None and not required:
                out.append(None)
                continue
            a = np.asarray(a, dtype=float)
            if a.shape != (n, 3) or not np.all(np.isfinite(a)):
                raise SetpointError(f"upload: {label} must be {n} finite NED vectors")
            if n and float(np.max(np.abs(a))) > limit:
                raise SetpointError(f"upload: a {label} exceeds {limit:g}")
            out.append(a)
        yaw = None
        if self.yaw_rad is not None:
            yaw = np.asarray(self.yaw_rad, dtype=float)
            if yaw.shape != (n,) or not np.all(np.isfinite(yaw)):
                raise SetpointError(f"upload: yaw must be {n} finite angles")
        return SetpointSeries(t_ms, out[0], out[1], out[2], yaw)


def live_trajectory(
    sp: Setpoint, t_s: float, horizon_s: float, position_ned_m=None, velocity_ned_m_s=None, yaw_rad: float | None = None
) -> Trajectory:
    """The path a live setpoint stands for, from ``t_s`` [s] over ``horizon_s`` [s].

    x(tau) = p + v tau + a tau^2 / 2, v(tau) = v + a tau (missing p = vehicle position, missing v =
    0, or the vehicle velocity for acceleration-only setpoints); yaw = setpoint yaw, else the
    vehicle's, turned by yaw_rate. A position-only setpoint is a one-sample hold.
    """
    here = None if position_ned_m is None else np.asarray(position_ned_m, dtype=float)
    p = sp.position_ned_m if sp.position_ned_m is not None else here
    if p is None:
        raise SetpointError("setpoint: velocity/acceleration setpoint needs the vehicle position, none yet")
    yaw0 = sp.yaw_rad if sp.yaw_rad is not None else (yaw_rad if yaw_rad is not None else 0.0)
    rate = sp.yaw_rate_rad_s or 0.0
    if sp.velocity_ned_m_s is None and sp.acceleration_ned_m_s2 is None and rate == 0.0:
        return Trajectory.hold(p, yaw_rad=yaw0, t_s=t_s)
    v = sp.velocity_ned_m_s
    if v is None:
        v = (
            np.asarray(velocity_ned_m_s, dtype=float)
            if (sp.acceleration_ned_m_s2 is not None and velocity_ned_m_s is not None)
            else np.zeros(3)
        )
    a = sp.acceleration_ned_m_s2 if sp.acceleration_ned_m_s2 is not None else np.zeros(3)
    tau = np.linspace(0.0, max(float(horizon_s), 1e-3), LIVE_SAMPLES)[:, None]
    pos = p + v * tau + 0.5 * a * tau * tau
    vel = v + a * tau
    acc = np.repeat(a[None, :], LIVE_SAMPLES, axis=0)
    yaw = yaw0 + rate * tau[:, 0]
    return Trajectory.from_arrays(t_s + tau[:, 0], pos, vel, acc, None, yaw)


def _who(sender) -> str:
    return "/".join(str(v) for v in sender) if isinstance(sender, tuple) else str(sender)


@dataclass(frozen=True)
class _Sender:
    """Offset-clock test state of one sender (module docstring)."""

    ref_stamp_ms: int | None  # reference future-stamped setpoint: its stamp ...
    ref_now_s: float  # ... the autopilot clock at its arrival [s]
    last_wall_s: float  # wall time of the sender's newest future-stamped setpoint [s]
    streamer: bool = False  # recognised as a live streamer with an offset clock


class OffboardInput:
    """The offboard setpoint source: the live stream's state and the upload trajectory.

    ``wall_s`` arguments are a wall clock [s] (stream freshness is a link property); ``now_s`` is
    the autopilot's clock [s] (trajectory times). :attr:`events` collects the texts of
    offset-clock reclassifications for the caller to report (and clear). ``params``: where the
    upload limits are read at each sample (None: their defaults).
    """

    def __init__(self, params: Mapping[str, float] | None = None) -> None:
        self.params = params
        self.live: Trajectory | None = None
        self.upload: Trajectory | None = None
        self.source: str | None = None  # 'live' | 'upload' | 'attitude' | None: the newest accepted
        self.attitude = None  # the newest SET_ATTITUDE_TARGET (autopilot.vehicle.attitude_offboard)
        self._live_wall: float | None = None  # arrival wall time of the newest live setpoint
        self._upload_yaw: float | None = None
        self._upload_sender = None  # who started the current upload
        self._upload_open = False  # sent sample by sample, not yet started by its uploader
        self._upload_wall: float | None = None  # wall time of the open upload's latest sample [s]
        self._heartbeats: dict = {}  # sender -> wall time of its latest HEARTBEAT [s] (bounded)
        self._senders: dict = {}  # sender -> _Sender
        self._far: dict = {}  # sender -> wall time of its newest setpoint beyond the upload horizon
        self.events: list[str] = []
        self.rejected = 0

    def reset(self) -> None:
        OffboardInput.__init__(self, self.params)

    def clear_upload(self) -> None:
        self.upload = None
        self._upload_yaw = None
        self._upload_sender = None
        self._upload_open = False
        self._upload_wall = None

    def heartbeat(self, sender, wall_s: float) -> None:
        """A HEARTBEAT from ``sender`` at ``wall_s``: keeps its open upload (module docstring)."""
        self._heartbeats.pop(sender, None)
        self._heartbeats[sender] = wall_s  # most recent last
        while len(self._heartbeats) > MAX_SENDERS:
            self._heartbeats.pop(next(iter(self._heartbeats)))

    def start_refusal(self, sender) -> str | None:
        """Why ``sender`` may not start OFFBOARD on the upload (None: it may): the upload is open
        and ``sender`` is not its uploader (None = the caller is the vehicle itself: may)."""
        if not (self.source == "upload" and self._upload_open and sender is not None):
            return None
        if self._upload_sender is None or sender == self._upload_sender:
            return None
        return (
            f"offboard denied: the upload from {_who(self._upload_sender)} is incomplete "
            f"({0 if self.upload is None else len(self.upload)} samples so far): only its uploader can start it"
        )

    def commit_upload(self) -> None:
        """OFFBOARD entered with the upload: it is complete (its uploader may go)."""
        self._upload_open = False

    def drop_stale(self) -> str | None:
        """Drop the upload, whose end has passed unflown; the text to say when it was still open
        (incomplete: its uploader never started it), else None."""
        text = None
        if self._upload_open and self.upload is not None:
            text = (
                f"offboard: upload of {len(self.upload)} samples from {_who(self._upload_sender)} discarded: "
                "its end passed before its uploader started it (incomplete)"
            )
        self.clear_upload()
        return text

    def orphaned(self, wall_s: float) -> str | None:
        """Discard an open upload whose uploader's heartbeats stopped :data:`UPLOAD_ORPHAN_S`
        ago; the text to say, or None."""
        heard = self._heartbeats.get(self._upload_sender)
        if not (self._upload_open and self.upload is not None and heard is not None):
            return None  # none open, or an uploader that does not heartbeat
        if wall_s - max(heard, self._upload_wall or heard) <= UPLOAD_ORPHAN_S:
            return None
        n, who = len(self.upload), _who(self._upload_sender)
        self.clear_upload()
        return (
            f"offboard: upload of {n} samples from {who} discarded: its uploader went silent "
            f"{UPLOAD_ORPHAN_S:g} s before starting it (incomplete)"
        )
        if self.source == "upload":
            self.source = "live" if self.live is not None else None

    def _offset_test(
        self, sender, stamp_ms: int, now_s: float, wall_s: float, period_s: float, loss_t_s: float
    ) -> tuple[bool, _Sender]:
        """For a future-stamped setpoint: (is it from a live streamer, the sender's new state).
        Pure: the caller commits the state once the setpoint is accepted."""
        st = self._senders.get(sender)
        if st is None or wall_s - st.last_wall_s > loss_t_s or now_s < st.ref_now_s:
            return False, _Sender(stamp_ms, now_s, wall_s)  # new, silent too long, or clock reset
        if st.streamer:
            return True, _Sender(stamp_ms, now_s, wall_s, True)
        d_clock = now_s - st.ref_now_s
        if d_clock < STREAM_TEST_PERIODS * period_s - 1e-9:
            return False, _Sender(st.ref_stamp_ms, st.ref_now_s, wall_s)  # too soon to tell: keep the reference
        d_stamp = (stamp_ms - st.ref_stamp_ms) * 1e-3
        streams = abs(d_stamp - d_clock) < 0.5 * d_clock + period_s
        return streams, _Sender(stamp_ms, now_s, wall_s, streams)

    def is_upload(self, time_boot_ms: int, now_s: float, period_s: float, upload_horizon_s: float) -> bool:
        """The classification rule of the module docstring. No margin beyond 1 ms is needed:
        clients stamping with their own, offset clock are caught by the streamer test, and an
        upload made while the clock stands still can then start right at ``now + 1 ms``."""
        dt = time_boot_ms * 1e-3 - now_s
        return 1e-3 - 1e-6 < dt <= upload_horizon_s  # 1 us: ms stamps vs float rounding

    def submit(
        self,
        sp: Setpoint,
        now_s: float,
        wall_s: float,
        period_s: float,
        horizon_s: float,
        upload_horizon_s: float,
        position_ned_m=None,
        velocity_ned_m_s=None,
        yaw_rad: float | None = None,
        sender=None,
    ) -> str:
        """Accept one setpoint (decoded to LOCAL NED by the MAVLink side,
        :mod:`autopilot.mavlink.position_target`); returns 'live' or 'upload'. Raises
        :class:`SetpointError`.

        ``horizon_s`` [s] is the stream-loss timeout (live path length, streamer silence);
        ``sender`` (e.g. (sysid, compid)) keys the offset-clock test (module docstring)."""
        tracked = None
        try:
            ahead_s = sp.time_boot_ms * 1e-3 - now_s
            if upload_horizon_s > 0 and ahead_s > upload_horizon_s:
                self._beyond_horizon(sender, ahead_s, wall_s, horizon_s, upload_horizon_s)
            future = upload_horizon_s > 0 and self.is_upload(sp.time_boot_ms, now_s, period_s, upload_horizon_s)
            if future:
                streams, tracked = self._offset_test(sender, sp.time_boot_ms, now_s, wall_s, period_s, horizon_s)
                future = not streams
            if future:
                self.extend_upload(SetpointSeries.of(sp), now_s, upload_horizon_s, yaw_rad)
                self._track(sender, tracked)
                if self._upload_sender is None:
                    self._upload_sender = sender
                    self._upload_open = sender is not None
                self._upload_wall = wall_s
                self.source = "upload"
                return "upload"
            traj = live_trajectory(sp, now_s, horizon_s, position_ned_m, velocity_ned_m_s, yaw_rad)
        except SetpointError:
            self.rejected += 1
            raise
        except ValueError as exc:  # from Trajectory: should not happen after validation
            self.rejected += 1
            raise SetpointError(f"setpoint: {exc}") from None
        if tracked is not None:
            old = self._senders.get(sender)
            if not (old is not None and old.streamer):
                discarded = self.upload is not None and self._upload_sender == sender
                self.events.append(
                    f"offboard: {_who(sender)} streams with clock offset {sp.time_boot_ms * 1e-3 - now_s:+.3f} s:"
                    f" its setpoints are live" + ("; its upload discarded" if discarded else "")
                )
            self._track(sender, tracked)
        self.live = traj
        self.clear_upload()
        self.source = "live"
        self._live_wall = wall_s
        return "live"

    def _beyond_horizon(self, sender, ahead_s: float, wall_s: float, loss_t_s: float, upload_horizon_s: float) -> None:
        """A stamp beyond the upload horizon: SetpointError from the upload's sender, else live."""
        if self.upload is not None and sender is not None and sender == self._upload_sender:
            raise SetpointError(
                f"upload: sample {ahead_s:.3f} s ahead of the clock, beyond COM_OF_UPL_H = {upload_horizon_s:g} s"
            )
        if self._far.pop(sender, -math.inf) < wall_s - loss_t_s:  # new, or silent for the loss timeout
            self.events.append(f"offboard: {_who(sender)} own clock {ahead_s:+.0f} s: live")
        self._far[sender] = wall_s
        if len(self._far) > MAX_SENDERS:
            self._far.pop(next(iter(self._far)))

    def _track(self, sender, state: _Sender | None) -> None:
        if state is None:
            return
        self._senders.pop(sender, None)
        self._senders[sender] = state  # most recent last
        while len(self._senders) > MAX_SENDERS:
            self._senders.pop(next(iter(self._senders)))

    def upload_batch(self, time_boot_ms, position_ned_m, velocity_ned_m_s, acceleration_ned_m_s2, yaw_rad,
                     now_s: float, upload_horizon_s: float) -> int:  # fmt: skip
        """A whole upload at once (the in-process runner, which holds the samples in memory: one
        call per sample would cost more than the flight): :meth:`extend_upload` of these arrays,
        the very rule the samples would meet arriving one by one. Starts a new upload (an
        existing one must be cleared first). Returns the sample count; SetpointError (nothing
        changed)."""
        if self.upload is not None:
            raise SetpointError("upload: an upload exists; clear the upload first")
        series = SetpointSeries(time_boot_ms, position_ned_m, velocity_ned_m_s, acceleration_ned_m_s2, yaw_rad)
        n = self.extend_upload(series, now_s, upload_horizon_s)
        self._upload_sender = None
        self._upload_open = False
        self.source = "upload"
        return n

    def extend_upload(
        self, series: SetpointSeries, now_s: float, upload_horizon_s: float, vehicle_yaw_rad: float | None = None
    ) -> int:
        """The upload rule, for both paths (a SET_POSITION_TARGET_LOCAL_NED sample, a batch):
        ``series`` appended to the upload (or starting it). Every value finite and within the
        setpoint limits; times strictly increasing, after the upload's last sample, stamped at
        least 1 ms after ``now_s`` [s] and at most ``upload_horizon_s`` [s] ahead; the implied
        speed and acceleration within COM_OF_UPL_V / COM_OF_UPL_A (:mod:`upload_limits`); at
        most :data:`MAX_UPLOAD_SAMPLES`. A missing yaw repeats the upload's last (the vehicle's,
        ``vehicle_yaw_rad``, for the first sample). Returns the samples added; SetpointError
        (nothing changed)."""
        s = series.checked()
        t_ms = s.time_boot_ms
        n = len(t_ms)
        up = self.upload
        have = 0 if up is None else len(up)
        if n == 0 or have + n > MAX_UPLOAD_SAMPLES:
            raise SetpointError(f"upload: {have} + {n} samples, at most {MAX_UPLOAD_SAMPLES} (and at least 1)")
        if not (upload_horizon_s > 0 and self.is_upload(int(t_ms[0]), now_s, 0.0, upload_horizon_s)
                and self.is_upload(int(t_ms[-1]), now_s, 0.0, upload_horizon_s)):  # fmt: skip
            raise SetpointError("upload: samples must be stamped 1 ms to the upload horizon after the clock")
        t_s = t_ms * 1e-3
        if n > 1 and not np.all(np.diff(t_ms) > 0):
            raise SetpointError("upload: sample times must increase strictly")
        if up is not None and not t_s[0] > up.t_end_s:
            raise SetpointError(
                f"upload: time {int(t_ms[0])} ms is not after the last sample "
                f"({round(up.t_end_s * 1e3)} ms); clear the upload first"
            )
        if problem := self._motion_problem(up, s, t_s):
            raise SetpointError(problem)
        yaw = s.yaw_rad
        if yaw is None:
            last = self._upload_yaw if self._upload_yaw is not None else (vehicle_yaw_rad or 0.0)
            yaw = np.full(n, last)
        if up is None:
            self.upload = Trajectory.from_arrays(t_s, s.position_ned_m, s.velocity_ned_m_s, s.acceleration_ned_m_s2,
                                                 None, yaw)  # fmt: skip
        else:
            for k in range(n):
                vel, acc = s.velocity_ned_m_s, s.acceleration_ned_m_s2
                up.append(t_s[k], s.position_ned_m[k], None if vel is None else vel[k],
                          None if acc is None else acc[k], float(yaw[k]))  # fmt: skip
        self._upload_yaw = float(yaw[-1])
        return n

    def _motion_problem(self, up: Trajectory | None, s: SetpointSeries, t_s: np.ndarray) -> str | None:
        """Why the series cannot follow ``up`` (None: no upload yet) under the upload limits."""
        if up is None:
            return upload_limits.batch_problem(
                t_s, s.position_ned_m, s.velocity_ned_m_s, s.acceleration_ned_m_s2, self.params
            )
        vel, acc = s.velocity_ned_m_s, s.acceleration_ned_m_s2
        first = Setpoint(
            s.position_ned_m[0], None if vel is None else vel[0], None if acc is None else acc[0], None, None, 0
        )
        problem = upload_limits.sample_problem(up, float(t_s[0]), first, self.params)
        if problem or len(t_s) == 1:
            return problem
        return upload_limits.batch_problem(
            np.concatenate([[up.t_end_s], t_s]), np.vstack([up.position_ned_m[-1:], s.position_ned_m]),
            s.velocity_ned_m_s, s.acceleration_ned_m_s2, self.params,
        )  # fmt: skip

    def note_attitude(self, setpoint, wall_s: float) -> None:
        """An accepted attitude/rate target (:mod:`autopilot.vehicle.attitude_offboard`) is the
        newest source: it replaces the live path and the upload, and keeps the stream fresh as a
        live setpoint does (same entry rule and loss failsafe)."""
        self.attitude = setpoint
        self.live = None
        self.clear_upload()
        self.source = "attitude"
        self._live_wall = wall_s

    def stream_ok(self, wall_s: float, loss_t_s: float) -> bool:
        """A live stream of >= 2 Hz is running: the newest live setpoint came within
        min(0.5 s, ``loss_t_s``) of ``wall_s`` (see :data:`STREAM_MIN_RATE_HZ`)."""
        w = self._live_wall
        return w is not None and wall_s - w <= min(1.0 / STREAM_MIN_RATE_HZ, loss_t_s)

    def stream_lost(self, wall_s: float, loss_t_s: float) -> bool:
        """No live setpoint for more than ``loss_t_s`` [s] of wall time."""
        return self._live_wall is None or wall_s - self._live_wall > loss_t_s

    def upload_ready(self, now_s: float) -> bool:
        """An upload exists and the clock has not passed its end."""
        return self.upload is not None and now_s <= self.upload.t_end_s

    def trajectory(self) -> Trajectory | None:
        """The newest source's trajectory (None for an attitude target: no path)."""
        if self.source == "upload":
            return self.upload
        if self.source == "live":
            return self.live
        return None
