"""Stranger commands and parameter tampering on the ground links, with and without a signing key,
while the genuine ground station hovers the vehicle at 3 m in HOLD.

With a key (``--signing-key``, the genuine ground station signs): a stranger sends, on the GCS
and the API link, an unsigned disarm (ARM_DISARM 0 with the force magic), an unsigned PARAM_SET,
a disarm signed with a wrong key, a disarm with the genuine stream's ids and a huge timestamp but
a bad signature (a forged timestamp that must not block the genuine stream), a replay of a
genuine signed PARAM_SET, and a correctly signed disarm from a stream first seen 2 minutes in
the past. What must hold: nothing changes (armed, HOLD, within 0.1 m, PAP_KV as the genuine
station last set it) and the genuine station's next signed command is still obeyed.

Without a key: a stranger heartbeating at 10 Hz from its own port, and sending valid requests,
must not redirect the telemetry: the genuine station keeps its LOCAL_POSITION_NED rate (>= 80 %).
(Without a key a heartbeating stranger is a ground station like any other and may get telemetry
too; it must not take it away.)
"""

from __future__ import annotations

import time

from integration.harness import HOLD_MODE
from pymavlink.dialects.v20 import common as mavlink2

from .conftest import SIGNING_KEY

FORCE = 21196.0
WRONG_KEY = bytes(32)[:-1] + b"\x01"


def signer(key: bytes, link_id: int = 0, timestamp: int | None = None, src=(255, 190)) -> mavlink2.MAVLink:
    """A pymavlink encoder that signs with ``key`` from ``timestamp`` [10 us since 2015-01-01]."""
    mav = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = timestamp if timestamp is not None else int((time.time() - 1420070400) * 1e5)
    return mav


def disarm(mav) -> bytes:
    return bytes(
        mav.command_long_encode(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, FORCE, 0, 0, 0, 0, 0).pack(mav)
    )


def param_set(mav, value: float) -> bytes:
    return bytes(mav.param_set_encode(1, 1, b"PAP_KV", value, mavlink2.MAV_PARAM_TYPE_REAL32).pack(mav))


def still_holding(h, kv: float) -> None:
    h.rig.assert_alive()
    hb = h.gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, hb
    assert h.gcs.get_param("PAP_KV").param_value == kv


def test_signed_links_ignore_strangers(hover_factory, figures):
    h = hover_factory(signed=True)
    gcs = h.gcs
    kv0 = gcs.get_param("PAP_KV").param_value
    # a genuine signed PARAM_SET, captured by the attacker, then undone by the genuine station
    genuine = signer(SIGNING_KEY, link_id=7)
    captured = param_set(genuine, kv0 + 0.5)
    stranger = h.stranger()
    stranger.send(captured, h.rig.ports.gcs_local)
    gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "PAP_KV" and abs(m.param_value - (kv0 + 0.5)) < 1e-6, 5.0)
    assert gcs.set_param("PAP_KV", kv0).param_value == kv0  # the genuine station, signed
    now_ts = int((time.time() - 1420070400) * 1e5)
    attacks = {
        "unsigned disarm": disarm(mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)),
        "unsigned PARAM_SET": param_set(mavlink2.MAVLink(None, srcSystem=255, srcComponent=190), 99.0),
        "disarm signed with a wrong key": disarm(signer(WRONG_KEY)),
        "forged huge timestamp, genuine stream ids": disarm(signer(WRONG_KEY, link_id=0, timestamp=2**47)),
        "replayed genuine PARAM_SET": captured,
        "signed disarm from a stream first seen 2 min ago": disarm(signer(SIGNING_KEY, 9, now_ts - 120 * 100_000)),
    }
    t0 = time.time()
    for _name, data in attacks.items():
        for port in (h.rig.ports.gcs_local, h.rig.ports.api_local):
            for _ in range(3):
                stranger.send(data, port)
            gcs.drain(0.2)
    fig = h.figures(t0, time.time(), after_s=1.0)
    ack = gcs.command_long(mavlink2.MAV_CMD_REQUEST_MESSAGE, float(mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    figures.record(
        "strangers with a signing key: " + "; ".join(attacks),
        "nothing changes (armed, HOLD, within 0.1 m, PAP_KV); the genuine station's next signed command obeyed",
        genuine_command_after=mavlink2.enums["MAV_RESULT"][ack.result].name,
        **fig,
    )
    still_holding(h, kv0)
    assert fig["hold_err_max_m"] < 0.1, fig
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED


def test_open_links_are_not_redirected_by_a_stranger(hover, figures):
    h = hover
    gcs = h.gcs

    def rate_of(a: float, b: float) -> float:
        """LOCAL_POSITION_NED received per *simulated* second between wall times a and b: the
        share of the stream that reaches the station, whatever the machine's load does to the
        lockstep rate."""
        win = [p for p in h.monitor.positions if a <= p[0] <= b]
        return (len(win) - 1) / (win[-1][1] - win[0][1]) if len(win) > 1 and win[-1][1] > win[0][1] else 0.0

    t_before = time.time()
    gcs.drain(1.5)
    before = rate_of(t_before, time.time())
    stranger = h.stranger()
    mav = mavlink2.MAVLink(None, srcSystem=42, srcComponent=190)
    hb = bytes(mav.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4).pack(mav))
    req = bytes(mav.param_request_read_encode(1, 1, b"PAP_KV", -1).pack(mav))
    t0 = time.time()
    next_hb = 0.0
    while time.time() - t0 < 3.0:
        if time.time() >= next_hb:
            for port in (h.rig.ports.gcs_local, h.rig.ports.api_local):
                stranger.send(hb, port)
                stranger.send(req, port)
            next_hb = time.time() + 0.1
        gcs.drain(0.01)
    t1 = time.time()
    during = rate_of(t0 + 0.5, t1)
    fig = h.figures(t0, t1, after_s=0.5)
    figures.record(
        "stranger heartbeating at 10 Hz to both ground links, no key",
        "the genuine station keeps >= 80 % of its LOCAL_POSITION_NED per simulated second",
        positions_per_sim_s_before=before,
        positions_per_sim_s_during=during,
        **fig,
    )
    assert during >= 0.8 * before, (before, during)
