"""sitl-gcs's tables of received messages are bounded (gcs_tools.link.tables), fed through the
link's own receive path (``Transport._note``) with what a stranger could send.

Criteria: 10^4 spoofed senders leave at most MAX_SOURCES of them (plus the vehicle's own, which
are never evicted, and the newest stranger); 10^4 chunks of one STATUSTEXT id leave one entry of
at most MAX_TEXT_CHARS; the texts since a position are still found after the table dropped old
ones (a bounded deque indexed by its length would lose them); tracks keep the newest samples.
"""

from __future__ import annotations

import types

from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.link import AUTOPILOT, SIMULATOR, GcsLink
from gcs_tools.link import tables as tb


def link() -> GcsLink:
    return GcsLink(types.SimpleNamespace(mav=mavlink2.MAVLink(None)), "fake:")


def msg_from(sysid: int, compid: int, m):
    m.pack(mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid))  # sets the header fields
    return m


def heartbeat(sysid, compid):
    return msg_from(sysid, compid, mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))


def statustext(compid, text, sid=0, seq=0, sysid=1):
    return msg_from(sysid, compid, mavlink2.MAVLink_statustext_message(4, text.encode(), sid, seq))


def test_latest_keeps_the_vehicle_and_at_most_max_sources_strangers():
    lk = link()
    lk._note(heartbeat(*AUTOPILOT))
    lk._note(heartbeat(*SIMULATOR))
    for k in range(10_000):
        lk._note(heartbeat(2 + k % 250, k // 250))
        if k % 1000 == 0:
            lk._note(msg_from(*AUTOPILOT, mavlink2.MAVLink_system_time_message(k, k)))
    table = lk.latest
    strangers = [s for s in table.sources if s not in (AUTOPILOT, SIMULATOR)]
    assert len(strangers) == tb.MAX_SOURCES
    assert len(table) <= 2 * tb.MAX_SOURCES + 4  # a few types per sender at most here
    assert lk.get("HEARTBEAT", AUTOPILOT) is not None and lk.get("HEARTBEAT", SIMULATOR) is not None
    assert lk.get("SYSTEM_TIME", AUTOPILOT).time_boot_ms == 9000
    last = (2 + 9_999 % 250, 9_999 // 250)
    assert ("HEARTBEAT", *last) in table and table.evicted == 10_000 - tb.MAX_SOURCES


def test_a_sender_heard_again_is_kept_over_older_ones():
    t = tb.LatestTable(max_sources=3)
    for s in [(9, 1), (9, 2), (9, 3)]:
        t[("HEARTBEAT", *s)] = s
    t[("HEARTBEAT", 9, 1)] = "again"  # (9, 1) is now the most recent
    t[("HEARTBEAT", 9, 4)] = "new"  # evicts (9, 2), the least recently heard
    assert set(t.sources) == {(9, 1), (9, 3), (9, 4)} and t[("HEARTBEAT", 9, 1)] == "again"


def test_one_statustext_id_repeated_forever_stays_one_bounded_entry():
    lk = link()
    for k in range(10_000):
        lk._note(statustext(190, "x" * 50, sid=7, seq=k % 256, sysid=42))
    assert len(list(lk.statustexts)) == 1
    (entry,) = lk.statustexts
    assert len(entry[2]) == tb.MAX_TEXT_CHARS


def test_texts_since_a_position_survive_the_table_dropping_old_ones():
    lk = link()
    for k in range(1000):
        lk._note(statustext(1, f"old {k}"))
    mark = len(lk.statustexts)
    assert mark == 1000 and len(list(lk.statustexts)) == tb.MAX_STATUSTEXTS
    lk._note(statustext(1, "denied: the reason"))
    assert lk.recent_statustext(mark) == "denied: the reason"
    assert lk.recent_statustext(-2) == "old 999; denied: the reason"
    assert lk.statustexts[-1][2] == "denied: the reason" and lk.statustexts
    assert lk.recent_statustext(0).count(";") == tb.MAX_STATUSTEXTS - 1  # the oldest kept on


def test_long_texts_in_chunks_are_joined():
    lk = link()
    for seq, chunk in enumerate(["a" * 50, "b" * 50, "c"]):
        lk._note(statustext(1, chunk, sid=3, seq=seq))
    lk._note(statustext(1, "next"))
    assert [e[2] for e in lk.statustexts] == ["a" * 50 + "b" * 50 + "c", "next"]


def test_tracks_keep_the_newest_samples():
    t = tb.Track(maxlen=100)
    for k in range(10_000):
        t.append(k)
    assert len(t) == 100 and t[0] == 9_900 and t[-1] == 9_999
    assert tb.Track().maxlen == tb.MAX_TRACK_SAMPLES
