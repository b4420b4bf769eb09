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
