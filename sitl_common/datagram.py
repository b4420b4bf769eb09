"""One UDP datagram -> the MAVLink messages in it, with pymavlink, never raising.

Both processes parse each datagram on its own: the parser is reset after it, so a truncated
frame dies with its datagram instead of swallowing the next one, and malformed bytes (bad CRC,
bad prefix, truncated frames, exceptions from pymavlink) are counted, not propagated.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2


class DatagramParser:
    """``parse(data)`` -> the valid messages of one datagram; :attr:`dropped` counts the rest."""

    def __init__(self, system_id: int, component_id: int):
        self.mav = mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True  # bad frames become BAD_DATA messages, not exceptions
        self.dropped = 0

    def _reset(self) -> None:
        p = self.mav
        p.buf = bytearray()
        p.buf_index = 0
        p.expected_length = mavlink2.HEADER_LEN_V1 + 2
        p.have_prefix_error = False

    def parse(self, data: bytes) -> list:
        p = self.mav
        try:
            msgs = p.parse_buffer(data) or []
        except Exception:  # malformed bytes must never reach the loop
            msgs = []
            self.dropped += 1
            self._reset()
        if p.buf_len() > 0:  # a truncated frame: it dies with its datagram
            self.dropped += 1
            self._reset()
        good = []
        for m in msgs:
            if m.get_msgId() < 0:  # BAD_DATA (bad CRC, prefix, length) or UNKNOWN
                self.dropped += 1
            else:
                good.append(m)
        return good
