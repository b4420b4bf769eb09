"""STATUSTEXT chunking shared by both processes (sitl_common.statustext)."""

from __future__ import annotations

from sitl_common.statustext import STATUSTEXT_CHARS, StatusTextChunker


def test_a_short_text_is_one_unchunked_message():
    assert StatusTextChunker().chunks("motor 1 off") == [(b"motor 1 off", 0, 0)]
    assert StatusTextChunker().chunks("") == [(b"", 0, 0)]


def test_a_long_text_is_chunked_under_one_id_and_ids_advance_and_wrap():
    texts = StatusTextChunker()
    text = "x" * (2 * STATUSTEXT_CHARS + 3) + "\u00e9"  # non-ASCII -> "?"
    parts = texts.chunks(text)
    assert [len(c) for c, _, _ in parts] == [50, 50, 4] and parts[-1][0].endswith(b"?")
    assert {i for _, i, _ in parts} == {1} and [s for _, _, s in parts] == [0, 1, 2]
    assert b"".join(c for c, _, _ in parts) == text.encode("ascii", "replace")
    assert texts.chunks("y" * 51)[0][1] == 2
    texts._id = 65535
    assert texts.chunks("z" * 51)[0][1] == 1  # 1..65535, never 0 (0 means "not chunked")
