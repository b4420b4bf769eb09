"""SET_ATTITUDE_TARGET from a pymavlink GCS through the processes: the protocol's edges.

Criteria: each refused target (throttle ignored, unknown mask bits, rates partly ignored without
an attitude, NaN quaternion, non-unit quaternion, thrust out of [0, 1], non-finite rate) gets a
STATUSTEXT naming the reason and OFFBOARD stays denied (no stream came of it); a truncated frame
and a target for another system change nothing (no text, no stream); the process keeps its
lockstep. Then a valid 20 Hz attitude stream enters OFFBOARD, climbs at 70 % thrust, and its loss
for COM_OF_LOSS_T falls back to HOLD.
"""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, HOLD_MODE, OFFBOARD_MODE

pytestmark = pytest.mark.integration
NAN = math.nan


def attitude_target(gcs, mask, q=(1.0, 0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), thrust=0.5, target=1):
    gcs.mav.set_attitude_target_send(0, target, AUTOPILOT_COMP, mask, q, *rates, thrust, (0.0, 0.0, 0.0))


BAD = [
    (dict(mask=7 | 64), "ignores the thrust"),
    (dict(mask=7 | 16), "unknown bits"),
    (dict(mask=128 | 2), "some body rates"),
    (dict(mask=7, q=(NAN, 0.0, 0.0, 0.0)), "quaternion is not finite"),
    (dict(mask=7, q=(0.5, 0.0, 0.0, 0.0)), "norm"),
    (dict(mask=7, thrust=1.01), "outside [0, 1]"),
    (dict(mask=128, rates=(0.0, NAN, 0.0)), "body rate is not finite"),
]


def test_attitude_target_edges_then_stream_and_loss(rig_factory):
    rig = rig_factory(sim_args=("--speed", "2"))
    gcs = rig.gcs
    rig.wait_lockstep()
    for kw, words in BAD:
        attitude_target(gcs, **kw)
        gcs.wait_for("STATUSTEXT", lambda m, w=words: w in m.text, timeout=5.0)

    # the link's own notices ("gcs link: new peer ..." at the tool's first heartbeat, which may come
    # after the refusals above) are not answers to the targets
    def answers():
        return [t for t in gcs.texts if not t[2].startswith("gcs link:")]

    n_texts = len(answers())
    attitude_target(gcs, 7, target=42)  # a stranger's target: not ours
    good = bytes(gcs.mav.set_attitude_target_encode(0, 1, AUTOPILOT_COMP, 7, (1, 0, 0, 0), 0, 0, 0, 0.5).pack(gcs.mav))
    gcs.conn.write(good[: len(good) // 2])  # truncated: dropped by the parser
    gcs.drain(0.5)
    assert len(answers()) == n_texts, answers()[n_texts:]
    gcs.arm()
    gcs.wait_armed(True)
    ack = gcs.command_long(mavlink2.MAV_CMD_DO_SET_MODE, 1, 6, 0)
    assert ack.result == mavlink2.MAV_RESULT_DENIED  # no valid stream: PX4's entry rule
    stream = gcs.every(0.05, lambda: attitude_target(gcs, 7, thrust=0.7))
    gcs.drain(0.3)
    gcs.set_mode(6)
    gcs.wait_mode(OFFBOARD_MODE, armed=True)
    gcs.wait_for("LOCAL_POSITION_NED", lambda m: m.z < -1.0, timeout=20.0)
    gcs.cancel(stream)
    gcs.wait_mode(HOLD_MODE, armed=True, timeout=10.0)
    assert any("offboard setpoints lost" in t for _, _, t in gcs.texts)
    rig.assert_alive()
