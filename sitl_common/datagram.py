"""One UDP datagram -> the MAVLink messages in it, with pymavlink, never raising.

Both processes parse each datagram on its own: the parser is reset after it, so a truncated
frame dies with its datagram instead of swallowing the next one, and malformed bytes (bad CRC,
bad prefix, truncated frames, exceptions from pymavlink) are counted, not propagated.
:meth:`DatagramParser.parse_bounded` stops after a message budget, so that one 64 KB datagram
of thousands of tiny frames costs a bounded amount of work.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2


def new_parser(system_id: int, component_id: int) -> mavlink2.MAVLink:
    """pymavlink's parser in robust mode: bad frames become BAD_DATA messages, not exceptions."""
    mav = mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.robust_parsing = True
    return mav


def reset_parser(p: mavlink2.MAVLink) -> None:
    """Forget whatever ``p`` holds of a datagram: a truncated frame never joins the next one."""
    p.buf = bytearray()
    p.buf_index = 0
    p.expected_length = mavlink2.HEADER_LEN_V1 + 2
    p.have_prefix_error = False


class DatagramParser:
    """``parse(data)`` -> the valid messages of one datagram; :attr:`dropped` counts the rest."""

    def __init__(self, system_id: int, component_id: int):
        self.mav = new_parser(system_id, component_id)
        self.dropped = 0

    def _reset(self) -> None:
        reset_parser(self.mav)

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

    def parse_bounded(self, data: bytes, budget: int) -> tuple[list, int, int]:
        """Like :meth:`parse`, but pymavlink looks at no more than ``budget`` (>= 1) frames (good
        or bad) of the datagram; the rest of it is dropped unparsed.

        Returns (valid messages, frames looked at, 1 if the datagram was cut short else 0). A cut
        datagram counts once in :attr:`dropped` besides its bad frames."""
        p = self.mav
        good = []
        used = 0
        try:
            m = p.parse_char(data)
            while m is not None:
                used += 1
                if m.get_msgId() < 0:  # BAD_DATA (bad CRC, prefix, length) or UNKNOWN
                    self.dropped += 1
                else:
                    good.append(m)
                if used >= budget:
                    break
                m = p.parse_char(b"")
        except Exception:  # malformed bytes must never reach the loop
            self.dropped += 1
            self._reset()
            return good, max(used, 1), 0
        cut = 0
        if p.buf_len() > 0:  # a truncated frame, or frames beyond the budget: they die with the datagram
            self.dropped += 1
            cut = 1 if used >= budget else 0
            self._reset()
        return good, max(used, 1), cut
