"""STATUSTEXT chunking, as both processes send it: a text longer than the message's 50
characters goes out in 50-character chunks that share an ``id`` (1..65535, one sequence per
sender) and carry their ``chunk_seq``; a text that fits is one message with ``id`` 0 (MAVLink's
"not chunked"). Pure: no sockets; the caller encodes and sends each chunk."""

from __future__ import annotations

STATUSTEXT_CHARS = 50  # the message's text field


class StatusTextChunker:
    """The chunk id sequence of one sender."""

    __slots__ = ("_id",)

    def __init__(self) -> None:
        self._id = 0

    def chunks(self, text: str) -> list[tuple[bytes, int, int]]:
        """``text`` (non-ASCII characters as ``?``) as [(chunk, id, chunk_seq)], at least one."""
        data = text.encode("ascii", "replace")
        n = STATUSTEXT_CHARS
        parts = [data[i : i + n] for i in range(0, len(data), n)] or [b""]
        text_id = 0
        if len(parts) > 1:
            self._id = self._id % 65535 + 1
            text_id = self._id
        return [(chunk, text_id, seq) for seq, chunk in enumerate(parts)]
