"""64 KB multi-frame floods on every port while the vehicle hovers at 3 m in HOLD.

Each datagram is ~64 KB of back-to-back valid MAVLink 2 frames (900-1500 frames): heartbeats
that claim to be the autopilot (1, 1), parameter reads that each ask for an answer, HIL_SENSOR
frames that claim to be the simulator, and COMMAND_LONG REQUEST_MESSAGE; sent from a stranger as
fast as one Python thread can for 3 s (``make test``) or 15 s (``make faults``).

What must hold: both processes keep running; the autopilot's heartbeat keeps coming to the
genuine ground station (gap < 2 s of wall time); lockstep keeps going (simulated time advances
during the flood at >= 5 % of its rate before: the attacker takes one of the two CPUs; on the
autopilot's ground links, which read at most a frame allowance per wall second and leave the
rest to the kernel, >= 40 %, issue 25's target, in ``make faults``, >= 25 % reduced); the
vehicle stays within 0.1 m of its hover point, armed, in HOLD. Reported: the answers the
stranger got (its requests are answered to it alone, within the per-poll frame budget).
"""

from __future__ import annotations

import time

import pytest
from integration.harness import HOLD_MODE
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil_codec import split_frames

from .campaign import MIN_RATE_SHARE, scaled
from .mutate import MAX_DATAGRAM

DURATION_S = scaled(3, 15)


def flood_datagram(kind: str) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    if kind == "heartbeats":
        msg = mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, 0, 0, 4)
    elif kind == "param_reads":
        mav.srcSystem, mav.srcComponent = 255, 190
        msg = mav.param_request_read_encode(1, 1, b"PAP_KV", -1)
    elif kind == "hil_sensor":
        mav.srcComponent = 25
        msg = mav.hil_sensor_encode(10**12, 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 1013, 0, 0, 20, 0x1FFF, 0)
    else:
        mav.srcSystem, mav.srcComponent = 255, 190
        msg = mav.command_long_encode(1, 1, mavlink2.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    out = bytearray()
    while True:
        frame = msg.pack(mav)
        if len(out) + len(frame) > MAX_DATAGRAM:
            return bytes(out)
        out += frame


# issue 25's target on the ground links; the reduced case (3 s against a 1 s baseline, on a
# machine other jobs share) is noisier than the 15 s of `make faults` and is held to less
RATE_SHARE = {"gcs": scaled(25, 40) / 100, "api": scaled(25, 40) / 100}  # else MIN_RATE_SHARE

CASES = {  # port -> the flood it gets
    "sim": ("heartbeats", "param_reads", "hil_sensor"),
    "autopilot_hil": ("hil_sensor", "heartbeats"),
    "gcs": ("param_reads", "requests", "heartbeats"),
    "api": ("param_reads", "requests", "heartbeats"),
}


@pytest.mark.parametrize("port_name", sorted(CASES))
def test_flood(port_name, hover, figures):
    h = hover
    port = h.port(port_name)
    datagrams = [flood_datagram(k) for k in CASES[port_name]]
    rate0 = h.baseline_rate()
    stranger = h.stranger()
    t0 = time.time()
    sent = 0
    while time.time() - t0 < DURATION_S:
        stranger.send(datagrams[sent % len(datagrams)], port)
        sent += 1
        if sent % 20 == 0:
            h.tick()
            stranger.drain()
    t1 = time.time()
    fig = h.figures(t0, t1, after_s=1.5, sim_rate_before=rate0)
    frames = min(len(split_frames(d)) for d in datagrams)
    figures.record(
        f"flood {port_name}",
        "alive, heartbeat gap < 2 s, simulated time advancing, hover within 0.1 m in HOLD",
        datagrams=sent,
        frames_per_datagram=frames,
        rate_share=fig["sim_rate"] / rate0 if rate0 else 0.0,
        **fig,
    )
    h.rig.assert_alive()
    assert fig["hb_gap_max_s"] < 2.0, fig
    assert fig["sim_rate"] >= RATE_SHARE.get(port_name, MIN_RATE_SHARE) * rate0, fig
    assert fig["hold_err_max_m"] < 0.1, fig
    hb = h.gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
