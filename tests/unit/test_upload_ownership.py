"""Issue 26 row 4: Ctrl-C during ``circle --upload`` left the partial upload in the autopilot and a
later ``mode offboard`` flew it. An upload sent sample by sample stays open until its uploader
starts it; another client cannot start an open upload, and an open upload whose uploader's
heartbeats stop for UPLOAD_ORPHAN_S is discarded with a STATUSTEXT (autopilot.vehicle.offboard)."""

import numpy as np
import pytest
from setpoints import send_setpoint

from autopilot.laws.types import VehicleState
from autopilot.mavlink import position_target as pt
from autopilot.mavlink.position_target import SetpointFields
from autopilot.param_table import make_param_store
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.decisions import FlightState, Level, Mode, Outcome
from autopilot.vehicle.offboard import UPLOAD_ORPHAN_S

pytestmark = pytest.mark.unit
PERIOD = 0.004
TOOL, OTHER = (255, 26), (255, 190)


def vs():
    return VehicleState(1.0, np.array([0.0, 0.0, -3.0]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))


@pytest.fixture
def c():
    c = Commander(make_param_store(), PERIOD)
    c.set_sim_link(True)
    c.on_imu(0.0, 0.0, 0.0, 0.0)  # in the air: arming holds there
    c.update(1.0, 100.0, vs())
    assert c.arm(1.0, 100.0, vs()).accepted and c.state is FlightState.HOLD
    c.pop_events()
    return c


def send_part(c, n=50, wall=100.0, sender=TOOL):
    for k in range(n):
        f = SetpointFields(1100 + 10 * k, pt.FRAME_LOCAL_NED, pt.IGNORE_YAW_RATE, 0.01 * k, 0.0, -3.0, 1.0, 0, 0,
                           0, 0, 0, 0.0, 0.0)  # fmt: skip
        assert send_setpoint(c, f, 1.0, wall, vs(), sender=sender).accepted
    c.on_peer_heartbeat(sender, wall)


def test_another_client_cannot_start_an_open_upload(c):
    send_part(c)
    d = c.set_mode(1.0, 100.5, vs(), Mode.OFFBOARD, OTHER)
    assert d.outcome is Outcome.DENIED and "incomplete (50 samples so far): only its uploader" in d.reason
    assert c.state is FlightState.HOLD


def test_an_interrupted_upload_is_discarded_when_its_uploader_goes_silent(c):
    send_part(c)
    c.check_links(1.0, 100.0 + UPLOAD_ORPHAN_S - 0.1)
    assert c.offboard.upload is not None
    c.check_links(1.0, 100.0 + UPLOAD_ORPHAN_S + 0.1)
    assert c.offboard.upload is None
    ((level, text),) = c.pop_events()
    assert level is Level.WARNING
    assert text.startswith("offboard: upload of 50 samples from 255/26 discarded: its uploader went silent")
    d = c.set_mode(1.0, 104.0, vs(), Mode.OFFBOARD, OTHER)  # the later `mode offboard` of the issue
    assert d.outcome is Outcome.DENIED and "no upload" in d.reason


def test_an_upload_started_by_its_uploader_is_complete_and_survives_it(c):
    send_part(c)
    assert c.set_mode(1.0, 100.5, vs(), Mode.OFFBOARD, TOOL).accepted
    assert c.state is FlightState.OFFBOARD
    c.check_links(1.0, 110.0)  # the uploader gone: it was started, so it is flown on
    assert c.offboard.upload is not None and c.state is FlightState.OFFBOARD


def test_an_uploader_that_never_heartbeats_keeps_its_upload(c):
    for k in range(5):
        f = SetpointFields(1100 + 10 * k, pt.FRAME_LOCAL_NED, pt.IGNORE_YAW_RATE, 0.0, 0.0, -3.0, 0, 0, 0, 0, 0, 0,
                           0.0, 0.0)  # fmt: skip
        assert send_setpoint(c, f, 1.0, 100.0, vs(), sender=TOOL).accepted
    c.check_links(1.0, 200.0)
    assert c.offboard.upload is not None


def test_an_open_upload_whose_end_passes_unstarted_is_discarded_and_said(c):
    send_part(c)  # samples at 1.1 s ... 1.59 s
    end_s = c.offboard.upload.t_end_s
    c.update(end_s + 0.01, 100.1, vs())  # its uploader still heartbeating: only its end has passed
    assert c.offboard.upload is None
    texts = [t for level, t in c.pop_events() if level is Level.WARNING]
    assert texts == [
        "offboard: upload of 50 samples from 255/26 discarded: "
        "its end passed before its uploader started it (incomplete)"
    ]


def test_a_complete_upload_whose_end_passes_goes_quietly(c):
    n = c.offboard.upload_batch(
        np.array([1100, 1200]), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(2), 1.0, 300.0
    )
    assert n == 2
    c.update(1.3, 100.1, vs())
    assert c.offboard.upload is None and not [t for level, t in c.pop_events() if "discarded" in t]
