"""Flying through the autopilot: its clock, trajectory upload, offboard entry, telemetry set-up.

Upload rule of the autopilot (``autopilot.vehicle.offboard``): a SET_POSITION_TARGET_LOCAL_NED whose
``time_boot_ms`` lies at least 1 ms after the autopilot's clock is an upload sample, executed at
that time of the autopilot's clock (simulated time in lockstep). Samples at or before ``now``
cannot be uploaded: :func:`gcs_tools.runners.plan.upload_samples` drops them (the autopilot holds
the first uploaded sample until then); :func:`upload_trajectory` sends what it keeps.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Callable

from gcs_tools.link import PX4_MAIN_OFFBOARD, GcsLink, LinkError, mavlink2, mode_name, px4_mode

TELEMETRY_IDS = {
    "LOCAL_POSITION_NED": mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    "ATTITUDE_QUATERNION": mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    "POSITION_TARGET_LOCAL_NED": mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
    "NAMED_VALUE_FLOAT": mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    "DEBUG_VECT": mavlink2.MAVLINK_MSG_ID_DEBUG_VECT,
    "ACTUATOR_OUTPUT_STATUS": mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS,
}
# Streams are scheduled on the autopilot clock by accumulating the interval; asking for slightly
# less than the control period makes every control step emit one (never a skipped step from
# float round-off), and the autopilot cannot emit more often than it steps.
INTERVAL_MARGIN = 0.975


def autopilot_time_s(link: GcsLink, timeout_s: float = 2.0) -> float:
    """The autopilot's clock [s] (simulated time in lockstep), from a TIMESYNC round trip."""
    ts1 = int(link.clock() * 1e9) & 0x7FFFFFFFFFFFFFFF  # a nonce the answer echoes
    for _ in range(4):
        link._send(link.mav.timesync_encode(0, ts1))
        try:
            msg = link.wait_for(lambda m: m.get_type() == "TIMESYNC" and m.ts1 == ts1, timeout_s / 4, "TIMESYNC answer")
            return msg.tc1 * 1e-9
        except LinkError:
            continue
    raise LinkError("the autopilot does not answer TIMESYNC: cannot read its clock")


@contextlib.contextmanager
def signals_deferred():
    """SIGINT and SIGTERM wait until the block is done (a clean-up that must not be cut short)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, OSError, ValueError):
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class SimulatorPause:
    """Simulated time stands still inside the ``with`` block, and runs again on every way out
    (return, exception, Ctrl-C, SIGTERM: ``sigterm_as_interrupt`` makes it one), the resume
    itself shielded from a second Ctrl-C. :attr:`paused`: the simulator acknowledged the pause
    (False: none answers, e.g. a vehicle without our simulator). :meth:`resume` ends it early.
    If this process dies without a word (SIGKILL), the simulator resumes by itself 3 s after our
    last heartbeat (``simulator.pause_lease``); ``sitl-gcs resume`` resumes it by hand."""

    def __init__(self, link: GcsLink, say: Callable[[str], None] | None = None):
        self.link = link
        self.say = say or (lambda text: None)
        self.paused = False
        self._unsure = False  # the pause may have landed though its ACK did not come

    def __enter__(self) -> SimulatorPause:
        try:
            self.link.pause_simulator(True, retries=1)
            self.paused = True
        except LinkError:
            self._unsure = True
        return self

    def resume(self) -> None:
        """Let simulated time run again (LinkError when the simulator does not acknowledge)."""
        if not (self.paused or self._unsure):
            return
        with signals_deferred():
            if self.paused:
                self.link.pause_simulator(False)
            else:
                with contextlib.suppress(LinkError):  # fire and forget: nobody may be there
                    self.link.pause_simulator(False, timeout_s=0.2, retries=0)
            self.paused = self._unsure = False

    def __exit__(self, *exc) -> None:
        try:
            self.resume()
        except LinkError as e:
            self.paused = self._unsure = False
            self.say(
                f"could not resume the simulator ({e}); it resumes by itself 3 s after this tool's last "
                "heartbeat, or run: sitl-gcs resume"
            )


def request_high_rate(link: GcsLink, rate_hz: float, names=tuple(TELEMETRY_IDS)) -> None:
    """SET_MESSAGE_INTERVAL for the control-rate telemetry the run log needs."""
    for name in names:
        link.set_message_interval(TELEMETRY_IDS[name], rate_hz / INTERVAL_MARGIN)


def heartbeat_state(link: GcsLink) -> tuple[bool, str]:
    hb = link.get("HEARTBEAT", link.autopilot)
    if hb is None:
        return False, "?"
    return bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED), mode_name(hb.custom_mode)


def wait_mode(link: GcsLink, armed: bool, mode: str, timeout_s: float = 3.0) -> None:
    """Wait for a HEARTBEAT showing ``armed`` and ``mode`` (LinkError with what was seen)."""

    def ok(m):
        return (
            m.get_type() == "HEARTBEAT"
            and (m.get_srcSystem(), m.get_srcComponent()) == link.autopilot
            and bool(m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED) == armed
            and mode_name(m.custom_mode) == mode
        )

    hb = link.get("HEARTBEAT", link.autopilot)
    if hb is not None and ok(hb):
        return
    try:
        link.wait_for(ok, timeout_s, f"HEARTBEAT {'armed' if armed else 'disarmed'} in {mode}")
    except LinkError:
        seen = heartbeat_state(link)
        raise LinkError(
            f"the autopilot did not reach {mode} ({'armed' if armed else 'disarmed'}) within "
            f"{timeout_s:g} s; it shows {seen[1]} ({'armed' if seen[0] else 'disarmed'})"
            + (f": {link.recent_statustext(-3)}" if link.statustexts else "")
        ) from None


def upload_trajectory(link: GcsLink, samples, progress: Callable[[int, int], None] | None = None) -> tuple[int, float]:
    """Send ``samples`` (a :class:`gcs_tools.runners.plan.UploadSamples`: already on the
    autopilot's millisecond grid, as the message carries them) as SET_POSITION_TARGET_LOCAL_NED.

    Returns (samples sent, autopilot time of the first one [s]). LinkError when the autopilot
    rejects one (its STATUSTEXT).
    """
    ms, pos, vel, acc, yaw = samples

    def gen():
        for i in range(len(ms)):
            yield link.setpoint_msg(
                int(ms[i]), pos[i], None if vel is None else vel[i], None if acc is None else acc[i], float(yaw[i])
            )

    total = len(ms)
    link.send_setpoints(gen(), progress=(lambda n: progress(n, total)) if progress else None)
    # Rejections come back as STATUSTEXT (e.g. a sample not after the previous one).
    link.pump(0.05)
    bad = [it[2] for it in link.statustexts if it[0] == 1 and it[2].startswith(("upload:", "setpoint:"))]
    if bad:
        raise LinkError(f"upload rejected by the autopilot: {bad[-1]}")
    return total, ms[0] * 1e-3


def enter_offboard(link: GcsLink, timeout_s: float = 3.0) -> None:
    """DO_SET_MODE OFFBOARD (PX4 main 6); arm when disarmed (the autopilot then arms straight into
    OFFBOARD); wait for the heartbeat that shows it."""
    armed, _ = heartbeat_state(link)
    link.set_mode(PX4_MAIN_OFFBOARD)
    if not armed:
        link.arm()
    wait_mode(link, True, "OFFBOARD", timeout_s)


__all__ = [
    "autopilot_time_s",
    "request_high_rate",
    "heartbeat_state",
    "wait_mode",
    "SimulatorPause",
    "signals_deferred",
    "upload_trajectory",
    "enter_offboard",
    "TELEMETRY_IDS",
    "px4_mode",
]
