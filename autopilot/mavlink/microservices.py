"""The small MAVLink services ground stations expect: PING, TIMESYNC (the autopilot clock:
simulated time in lockstep, which ``sitl-gcs`` reads to stamp uploads), and FTP's NAK (so
MAVProxy and QGroundControl fall back to the parameter protocol at once instead of after a
timeout)."""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.service_port import HandlerLink, NodePort
from autopilot.ports import ClockPort

FTP_NAK = 129
FTP_ERR_UNKNOWN_COMMAND = 9


class Microservices:
    """Args: ``host`` (``now_s``), ``node`` (``mav``, ``send_msg``, ``statustext``)."""

    def __init__(self, host: ClockPort, node: NodePort):
        self.host = host
        self.node = node

    def handlers(self) -> dict:
        return {
            mavlink2.MAVLINK_MSG_ID_PING: self.on_ping,
            mavlink2.MAVLINK_MSG_ID_TIMESYNC: self.on_timesync,
            mavlink2.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self.on_ftp,
            mavlink2.MAVLINK_MSG_ID_REQUEST_DATA_STREAM: lambda msg, link: None,  # accepted, ignored (as PX4)
        }

    def on_ping(self, msg, link: HandlerLink) -> None:
        if msg.target_system == 0 and msg.target_component == 0:  # a request, not an answer
            mav = self.node.mav
            self.node.send_msg(
                mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()), link
            )

    def on_timesync(self, msg, link: HandlerLink) -> None:
        if msg.tc1 == 0:
            self.node.send_msg(self.node.mav.timesync_encode(int(self.host.now_s * 1e9), msg.ts1), link)

    def on_ftp(self, msg, link: HandlerLink) -> None:
        """Always NAK (error 'unknown command')."""
        req = bytes(msg.payload)
        seq = struct.unpack_from("<H", req, 0)[0] if len(req) >= 2 else 0
        session = req[2] if len(req) > 2 else 0
        opcode = req[3] if len(req) > 3 else 0
        payload = bytearray(251)
        struct.pack_into("<HBBBBBxI", payload, 0, (seq + 1) & 0xFFFF, session, FTP_NAK, 1, opcode, 0, 0)
        payload[12] = FTP_ERR_UNKNOWN_COMMAND
        mav = self.node.mav
        self.node.send_msg(
            mav.file_transfer_protocol_encode(0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload)), link
        )
