"""The ground station's MAVLink 2 link: the ONE module of ``gcs_tools`` that speaks MAVLink.

A :class:`GcsLink` wraps a pymavlink ``mavutil`` connection (any URL it knows: ``udpin:``,
``udpout:``, ``tcp:``, serial), identifies itself as system 255, component 190 (a GCS), sends a
HEARTBEAT every second while it is used, and gives the operations the ``sitl-gcs`` commands need:

- :meth:`GcsLink.wait_heartbeat`: the autopilot's (system 1, component 1) HEARTBEAT, with a timeout;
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

from gcs_tools.link.operations import VehicleOperations
from gcs_tools.link.transport import (
    AUTOPILOT,
    DEFAULT_URL,
    MAV_CMD_USER_1,
    SIMULATOR,
    CommandFailed,
    LinkError,
    TlogSink,
    Transport,
    decode_param,
    encode_int_param,
    mavlink2,
    px4_mode,
)
from sitl_common.px4 import PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD, PX4_SUB_AUTO_LAND, PX4_SUB_AUTO_LOITER, mode_name


class GcsLink(VehicleOperations, Transport):
    """The ground station's link (module docstring): transport plus vehicle operations."""


def open_autopilot(url: str = DEFAULT_URL, timeout_s: float = 10.0, signing_key: bytes | None = None) -> GcsLink:
    """Open ``url`` (MAVLink 2 signing with ``signing_key``) and wait for the autopilot's
    heartbeat; LinkError (link closed) otherwise."""
    link = GcsLink.open(url, signing_key=signing_key)
    try:
        link.wait_heartbeat(timeout_s)
    except LinkError:
        link.close()
        raise
    link.heartbeat(force=True)
    return link


__all__ = [
    "GcsLink",
    "LinkError",
    "CommandFailed",
    "TlogSink",
    "open_autopilot",
    "DEFAULT_URL",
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
