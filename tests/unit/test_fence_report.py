"""Geofence breaches are kept in the report: the autopilot's "geofence breached: ..." STATUSTEXT
in a .tlog becomes the run log's ``geofence_breaches`` (the simulated time it came at, the
reason) and a line of the report's summary; the in-process runner records the commander's."""

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
from test_gcs_log_to_runlog import _run, _write  # noqa: E402

from gcs_tools.log_to_runlog import read_tlog, tlog_to_runlog  # noqa: E402
from gcs_tools.report import summary_markdown  # noqa: E402

pytestmark = pytest.mark.unit


def test_breach_text_reaches_the_report(tmp_path):
    p = tmp_path / "a.tlog"
    _run(p)
    links = {c: mavlink2.MAVLink(None, srcSystem=1, srcComponent=c) for c in (1, 25)}
    msgs = [(links[m.get_srcComponent()], m) for _, m in read_tlog(p)]  # re-packed with their own sources
    text = links[1].statustext_encode(mavlink2.MAV_SEVERITY_CRITICAL, b"geofence breached: outside the inclusion areas")
    msgs.insert(len(msgs) // 2, (links[1], text))
    _write(p, msgs)
    log = tlog_to_runlog(p, control_rate_hz=250.0, t_offset_s=0.0)
    ((t_s, why),) = log.metadata["geofence_breaches"]
    assert why == "outside the inclusion areas" and 0.0 < t_s < 0.2
    assert "- **geofence breached** at t = " in summary_markdown(log, {}, [], {})


def test_every_failsafe_event_reaches_the_report_whatever_its_severity(tmp_path):
    """The offboard stream-loss failsafe is a WARNING (PX4's): it goes on record by its
    "failsafe: " opening, with its time, as the CRITICAL ones do; an INFO text does not."""
    from types import SimpleNamespace

    from autopilot.vehicle.failsafes import FAILSAFE_PREFIX, LinkFailsafes

    lost = SimpleNamespace(source="live", stream_lost=lambda wall_s, loss_s: True)
    (fs,) = LinkFailsafes({}).check(lost, 10.0, 1.0)  # the autopilot's own text and level
    assert fs.text == FAILSAFE_PREFIX + "offboard setpoints lost: holding"
    p = tmp_path / "a.tlog"
    _run(p)
    links = {c: mavlink2.MAVLink(None, srcSystem=1, srcComponent=c) for c in (1, 25)}
    msgs = [(links[m.get_srcComponent()], m) for _, m in read_tlog(p)]
    warning = links[1].statustext_encode(mavlink2.MAV_SEVERITY_WARNING, fs.text.encode())
    info = links[1].statustext_encode(mavlink2.MAV_SEVERITY_INFO, b"offboard (live)")
    msgs.insert(len(msgs) // 2, (links[1], warning))
    msgs.insert(len(msgs) // 3, (links[1], info))
    _write(p, msgs)
    log = tlog_to_runlog(p, control_rate_hz=250.0, t_offset_s=0.0)
    ((t_s, what),) = log.metadata["failsafes"]
    assert what == fs.text and 0.0 < t_s < 0.2
    assert f"s: **{fs.text}**" in summary_markdown(log, {}, [], {})
