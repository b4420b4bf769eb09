"""simulator.mavlink.peers: the pinned HIL peer and the client table, pure (wall times given)."""

from __future__ import annotations

from simulator.mavlink.peers import CLIENT_TIMEOUT_S, MAX_CLIENTS, PEER_SILENCE_S, ClientTable, HilPeer

A, B = ("127.0.0.1", 1000), ("127.0.0.1", 2000)


def _stats() -> dict[str, int]:
    return {"peer_switches": 0, "peer_refused": 0}


def test_first_heartbeat_adopts_a_silence_switch_is_said_and_the_displaced_reclaims():
    peer = HilPeer(None, _stats())
    assert peer.heartbeat(A, 0.0, None).adopted and peer.addr == A
    assert not peer.heartbeat(B, PEER_SILENCE_S * 0.5, None).adopted  # A is not silent yet
    switch = peer.heartbeat(B, PEER_SILENCE_S + 0.1, None)
    assert switch.adopted and switch.switch == "sim: HIL peer now 127.0.0.1:2000 (127.0.0.1:1000 silent)"
    back = peer.heartbeat(A, PEER_SILENCE_S + 0.2, None)  # B is not silent, but A was displaced
    assert back.adopted and back.switch == "sim: HIL peer now 127.0.0.1:1000 (back)" and peer.addr == A
    assert not peer.heartbeat(B, PEER_SILENCE_S + 0.3, None).adopted  # B may not reclaim in turn
    assert peer.stats["peer_switches"] == 2


class _Auth:
    def check(self, frame: bytes) -> str:
        return "ok" if frame == b"signed" else "unsigned"


def test_with_a_pair_secret_only_an_authenticated_heartbeat_adopts_and_refusals_are_said_rarely():
    peer = HilPeer(_Auth(), _stats())  # a stand-in for HilAuth (check only)
    first = peer.heartbeat(A, 0.0, b"plain")
    assert not first.adopted and first.refusal == "heartbeat from 127.0.0.1:1000 unsigned"
    assert peer.heartbeat(A, 1.0, None).refusal is None  # refused again, not said again yet
    assert peer.heartbeat(A, 2.0, b"signed").adopted and peer.stats["peer_refused"] == 2


def test_client_table_is_bounded_and_expires():
    clients = ClientTable()
    for port in range(MAX_CLIENTS + 3):
        clients.seen(("127.0.0.1", port), 0.0)
    assert len(clients) == MAX_CLIENTS and ("127.0.0.1", MAX_CLIENTS) not in clients
    clients.seen(("127.0.0.1", 0), CLIENT_TIMEOUT_S)  # refreshed
    clients.expire(CLIENT_TIMEOUT_S + 0.1)
    assert list(clients) == [("127.0.0.1", 0)]
