"""The ground station's MAVLink 2 link: the ONE module of ``gcs_tools`` that speaks MAVLink.

A :class:`GcsLink` wraps a pymavlink ``mavutil`` connection (any URL it knows: ``udpin:``,
``udpout:``, ``tcp:``, serial; by default ``udpout:`` to the autopilot's GCS link, local port
18570 + instance, where our HEARTBEAT makes us one of its peers, :func:`autopilot_url`),
identifies itself as system 255, component 190 (a GCS), sends a HEARTBEAT every second while it
is used, and gives the operations the ``sitl-gcs`` commands need:

- :func:`open_autopilot`: finds the vehicle by its heartbeat (the only one heard, or ``sysid``)
  and talks to it from then on (``link.autopilot`` = (its system, 1), ``link.simulator`` = (its
  system, 25)); :meth:`GcsLink.wait_heartbeat`: its HEARTBEAT, with a timeout;
- :meth:`GcsLink.command_long`: COMMAND_LONG with COMMAND_ACK handling and retries (``confirmation``
  counts the retries, MAVLink's rule); ``MAV_RESULT_IN_PROGRESS`` keeps waiting;
- :meth:`GcsLink.param_get` / :meth:`GcsLink.param_set`: the parameter protocol on the autopilot
  (component 1) or on the simulator (component 25), which the autopilot routes; integer
  parameters of the autopilot are sent bytewise (PX4's convention, ``MAV_PARAM_TYPE_INT32``);
- :meth:`GcsLink.set_message_interval` (MAV_CMD_SET_MESSAGE_INTERVAL);
- :meth:`GcsLink.send_setpoints`: SET_POSITION_TARGET_LOCAL_NED, several per datagram on UDP, with
  a PING round trip every ``chunk`` messages as flow control (the PING answer proves that the
  autopilot has read everything sent before it, so an upload cannot overflow its socket);
- :meth:`GcsLink.recv` / :meth:`GcsLink.pump`: the receive loop; the latest message of each type
  per (system, component) is kept in :attr:`GcsLink.latest`, STATUSTEXTs in
  :attr:`GcsLink.statustexts`; every received and sent message can go to a ``.tlog``;
- :meth:`GcsLink.enable_signing` (``GcsLink.open(..., signing_key=KEY)``): MAVLink 2 signing,
  everything sent signed, only frames signed with the key accepted.

Errors are :class:`LinkError` with a message for the operator (never a bare socket error).
Wall-clock waits use the injected ``clock`` (``time.monotonic`` by default).
"""

from __future__ import annotations

from collections.abc import Callable

from gcs_tools.link.operations import VehicleOperations
from gcs_tools.link.transport import (
    AUTOPILOT,
    DEFAULT_URL,
    GCS_COMPONENT,
    GCS_LOCAL_PORT,
    MAV_CMD_USER_1,
    PAUSER_COMPONENT,
    SIMULATOR,
    CommandFailed,
    LinkError,
    TlogSink,
    Transport,
    autopilot_url,
    decode_param,
    encode_int_param,
    mavlink2,
    px4_mode,
)
from sitl_common.px4 import PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD, PX4_SUB_AUTO_LAND, PX4_SUB_AUTO_LOITER, mode_name


class GcsLink(VehicleOperations, Transport):
    """The ground station's link (module docstring): transport plus vehicle operations."""


WAIT_NOTICE_S = 1.0  # say what we wait for after this long without the autopilot's heartbeat
# A listening link (udpin: 14550, where every instance sends) may hear several vehicles: after the
# first heartbeat, listen this long for the others (each heartbeats at least once per wall second).
DISCOVERY_WINDOW_S = 1.2


def listens(url: str) -> bool:
    """Whether a link on ``url`` may hear several vehicles (it listens rather than sending to one
    autopilot's port, as ``udpout:`` and ``tcp:`` do)."""
    return url.split(":", 1)[0] in ("udpin", "udp", "udpbcast", "tcpin")


def choose_vehicle(link: GcsLink, sysid: int | None, window_s: float) -> int:
    """The system ``link`` talks to (selected on it): ``sysid`` when given, else the only vehicle
    heard (after listening ``window_s`` more); LinkError listing them when there are several."""
    if sysid is None:
        if window_s > 0:
            link.pump(window_s)
        if len(link.vehicles) > 1:
            raise LinkError(f"{len(link.vehicles)} vehicles on {link.url}: {link.vehicles.describe()}; give --sysid N")
        sysid = next(iter(link.vehicles))
    link.select_system(sysid)
    return sysid


def open_autopilot(
    url: str = DEFAULT_URL,
    timeout_s: float = 10.0,
    signing_key: bytes | None = None,
    waiting: Callable[[str], None] | None = None,
    component: int = GCS_COMPONENT,
    sysid: int | None = None,
) -> GcsLink:
    """Open ``url`` (MAVLink 2 signing with ``signing_key``) and wait for the autopilot's
    heartbeat; LinkError (link closed) otherwise. ``sysid``: the vehicle's system id; None: the
    one vehicle heard (:func:`choose_vehicle`; an error listing them when several answer, as on
    ``udpin:`` 14550 with a fleet). ``waiting``: told once, after :data:`WAIT_NOTICE_S` without
    a heartbeat, what is being waited for (no silent wait). ``component``: our MAVLink component
    id (:data:`PAUSER_COMPONENT` for a tool that pauses)."""
    link = GcsLink.open(url, signing_key=signing_key, source_component=component)
    if sysid is not None:
        try:
            link.select_system(sysid)
        except LinkError:
            link.close()
            raise
    try:
        link.heartbeat(force=True)  # a peer from now on (udpout:); nobody to send to yet on udpin:
        try:  # and a heartbeat back at once rather than at the autopilot's next 1 Hz one (system 0: any)
            link._send(
                link.mav.command_long_encode(sysid or 0, AUTOPILOT[1], mavlink2.MAV_CMD_REQUEST_MESSAGE, 0, *[0] * 7)
            )
        except OSError:
            pass
        first = min(timeout_s, WAIT_NOTICE_S) if waiting is not None else timeout_s
        try:
            link.wait_heartbeat(first, any_vehicle=sysid is None)
        except LinkError:
            if first >= timeout_s:
                raise
            waiting(f"waiting for the autopilot on {url} (up to {timeout_s:g} s) ...")
            link.wait_heartbeat(timeout_s - first, any_vehicle=sysid is None)
        choose_vehicle(link, sysid, DISCOVERY_WINDOW_S if listens(url) else 0.0)
    except LinkError as exc:
        link.close()
        hint = ""
        refused = [item[2] for item in link.statustexts.since(0) if "refused" in item[2]]
        if refused:  # the autopilot heard us and said why it does not answer (a full peer table)
            hint = f"; the autopilot said: {refused[-1]}"
        elif url.startswith("udpout:") and "heard" not in str(exc):
            hint = "; the autopilot's GCS link listens on 18570 + its -i N: give the same -i, or --connect URL"
        raise LinkError(f"{exc}{hint}".replace(f"within {timeout_s - first:g} s", f"within {timeout_s:g} s")) from None
    link.heartbeat(force=True)
    return link


__all__ = [
    "GcsLink",
    "LinkError",
    "CommandFailed",
    "TlogSink",
    "open_autopilot",
    "choose_vehicle",
    "DEFAULT_URL",
    "GCS_LOCAL_PORT",
    "GCS_COMPONENT",
    "PAUSER_COMPONENT",
    "autopilot_url",
    "AUTOPILOT",
    "SIMULATOR",
    "MAV_CMD_USER_1",
    "mode_name",
    "px4_mode",
    "decode_param",
    "encode_int_param",
    "mavlink2",
    "PX4_MAIN_OFFBOARD",
    "PX4_MAIN_AUTO",
    "PX4_SUB_AUTO_LOITER",
    "PX4_SUB_AUTO_LAND",
]
