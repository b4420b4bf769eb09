"""Watching the vehicle while a flying command runs (``circle``, ``takeoff``, ``goto``, ``mission``):
the command fails (exit 1, one line with the reason) when the vehicle crashed, flipped, was
disarmed by a failsafe, or never reached the target.

What counts, from what the autopilot says and shows:

- the autopilot's failure detector and failsafes (``autopilot.vehicle.crash_detector``): a
  STATUSTEXT of severity CRITICAL or worse from the autopilot (``flip detected ...``, ``crash
  detected ...``, ``failsafe: disarmed (flip)``, ``GCS link lost``, ``battery critical``): the
  reason is that text;
- its HEARTBEAT disarmed while the command expects it armed: "disarmed" with the vehicle's last
  texts as the reason.

:class:`VehicleWatch` remembers where the command began (texts before it are not its failures).
"""

from __future__ import annotations

from gcs_tools.link import AUTOPILOT, LinkError, mavlink2

CRITICAL = mavlink2.MAV_SEVERITY_CRITICAL  # 2: and EMERGENCY 0, ALERT 1


class FlightFailure(LinkError):
    """The vehicle crashed, flipped, was disarmed or did not reach the target (exit 1)."""


class VehicleWatch:
    """Args: ``link`` (a :class:`gcs_tools.link.GcsLink`), ``what`` (the command's words, the
    start of every failure message)."""

    def __init__(self, link, what: str):
        self.link = link
        self.what = what
        self.since = len(link.statustexts)

    def alarms(self) -> list[str]:
        """The autopilot's CRITICAL (or worse) texts since the watch began."""
        return [
            text
            for comp, sev, text, _id in self.link.statustexts.since(self.since)
            if comp == AUTOPILOT[1] and sev <= CRITICAL
        ]

    def texts(self, n: int = 3) -> str:
        items = self.link.statustexts.since(self.since)[-n:]
        return "; ".join(text for comp, _sev, text, _id in items if comp == AUTOPILOT[1])

    def armed(self) -> bool | None:
        hb = self.link.get("HEARTBEAT", self.link.autopilot)
        return None if hb is None else bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)

    def problem(self, expect_armed: bool = True) -> str | None:
        """Why the flight failed so far, or None."""
        alarms = self.alarms()
        if alarms:
            return "; ".join(alarms)
        if expect_armed and self.armed() is False:
            said = self.texts()
            return "the vehicle disarmed" + (f" ({said})" if said else "")
        return None

    def check(self, expect_armed: bool = True) -> None:
        """:class:`FlightFailure` with the reason when :meth:`problem` finds one."""
        why = self.problem(expect_armed)
        if why:
            raise FlightFailure(f"{self.what} failed: {why}")

    def fail(self, why: str) -> None:
        """A failure the command found itself (e.g. the target not reached); a watched problem,
        when there is one, is the better reason."""
        self.check(expect_armed=True)
        raise FlightFailure(f"{self.what} failed: {why}")


def local_position(link):
    return link.get("LOCAL_POSITION_NED", link.autopilot)


def wait_until(
    watch: VehicleWatch, arrived, budget_sim_s: float, what: str, wall_cap_s: float = 600.0, expect_armed: bool = True
):
    """Pump until ``arrived(lp)`` (the latest LOCAL_POSITION_NED) holds; :class:`FlightFailure`
    on a watched problem, or when ``budget_sim_s`` of simulated time (the vehicle's clock, judged
    on its LOCAL_POSITION_NED stamps) or ``wall_cap_s`` of wall time (a paused simulator) passed
    first (``expect_armed``: a disarmed vehicle is a failure). Returns the last position."""
    link = watch.link
    lp = local_position(link)
    t_start = None if lp is None else lp.time_boot_ms * 1e-3
    wall_end = link.clock() + wall_cap_s
    while True:
        link.pump(0.05)
        watch.check(expect_armed)
        lp = local_position(link)
        if lp is None:
            if link.clock() > wall_end:
                watch.fail(f"{what}: no LOCAL_POSITION_NED from the vehicle")
            continue
        if t_start is None:
            t_start = lp.time_boot_ms * 1e-3
        if arrived(lp):
            return lp
        if lp.time_boot_ms * 1e-3 - t_start > budget_sim_s or link.clock() > wall_end:
            watch.fail(
                f"{what}: not there after {lp.time_boot_ms * 1e-3 - t_start:.1f} s; the vehicle is at N E D "
                f"[{lp.x:+.2f} {lp.y:+.2f} {lp.z:+.2f}] m"
            )


__all__ = ["VehicleWatch", "FlightFailure", "CRITICAL", "wait_until", "local_position"]
