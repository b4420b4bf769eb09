"""``sitl-gcs view`` over HTTP, no browser: a real simulator + autopilot pair and the view as a
peer of the autopilot's GCS link.

Criteria: the page and its scripts come from the tool (no other origin named in the page); a
file outside the static folder and a foreign Host header are refused; the event stream's
positions are the autopilot's LOCAL_POSITION_NED of the same time stamps (to 1e-6 m, the
test's own peer hears them); a command without the token, with a wrong token, with a wrong
content type, bad JSON or an unknown command is refused (403 / 415 / 400) and the vehicle stays
disarmed; ``pause`` makes the stream show PAUSED, ``resume`` running; ``arm`` with the token is
ACCEPTED and the vehicle arms, ``takeoff`` 1.5 m too and it climbs, ``rtl`` and ``land`` too
(it is in LAND); SIGTERM ends the view with 0;
``sitl-gcs compare`` takes the autopilot's .tlog of the flight as a run.
"""

from __future__ import annotations

import io
import json
import time

import pytest

from gcs_tools.cli import main

from .harness import ARMED_FLAG, LAND_MODE
from .view_helpers import heard_positions, sse_events, start_view

pytestmark = pytest.mark.slow  # ~18 s: a real pair, pause and resume on the 1 Hz heartbeat, a take-off


def test_view_serves_telemetry_and_guards_commands(rig_factory, tmp_path):
    rig = rig_factory(sim_args=("--speed", "4"))
    heard = heard_positions(rig)
    view = start_view(tmp_path, [f"udpout:127.0.0.1:{rig.ports.gcs_local}"])
    try:
        status, page, ctype = view.get("/")
        assert status == 200 and ctype.startswith("text/html"), (status, page[:200])
        assert b"/static/view.js" in page and b"http" not in page.replace(b'lang="en"', b"")  # no CDN, no other origin
        for name in ("plot.js", "view.js", "view.css"):
            assert view.get(f"/static/{name}")[0] == 200
        assert view.get("/static/../server.py")[0] == 404
        assert view.get("/api/meta", host="attacker.example:80")[0] == 403
        meta = json.loads(view.get("/api/meta")[1])
        assert meta["systems"] == [1] and meta["commands"] is True

        # the stream's rows are the autopilot's positions of the same time stamps
        fields = meta["fields"]
        it, ix = fields.index("t_s"), fields.index("x_m")
        compared = 0
        deadline = time.monotonic() + 30.0
        for doc in sse_events(view):
            rig.gcs.drain(0.02)
            for row in doc["vehicles"]["1"]["rows"]:
                ms = round(row[it] * 1000)
                if ms in heard:
                    assert max(abs(a - b) for a, b in zip(row[ix : ix + 3], heard[ms])) < 1e-6, (row, heard[ms])
                    compared += 1
            if compared >= 20 or time.monotonic() > deadline:
                break
        assert compared >= 20, f"only {compared} rows matched the test's own LOCAL_POSITION_NED"

        arm = json.dumps({"system": 1, "command": "arm"}).encode()
        assert view.post(arm)[0] == 403
        assert view.post(arm, token="not-the-token")[0] == 403
        assert view.post(arm, token=view.token, content_type="text/plain")[0] == 415
        status, doc = view.post(b"{oops", token=view.token)
        assert status == 400 and "not JSON" in doc["error"]
        status, doc = view.post(b'{"system": 1, "command": "selfdestruct"}', token=view.token)
        assert status == 400 and "unknown command" in doc["error"]
        rig.gcs.drain(0.5)
        assert not rig.gcs.heartbeat().base_mode & ARMED_FLAG, "a refused command armed the vehicle"

        # pause: the simulator's heartbeat says so and the stream shows PAUSED; resume: running again
        for command, shown in (("pause", "PAUSED"), ("resume", "running")):
            status, doc = view.post(json.dumps({"system": 1, "command": command}).encode(), token=view.token)
            assert status == 200 and doc["ok"], doc
            deadline = time.monotonic() + 30.0
            for update in sse_events(view):
                if update["vehicles"]["1"]["status"]["sim"] == shown:
                    break
                assert time.monotonic() < deadline, f"the stream never showed {shown} after {command}"

        status, doc = view.post(arm, token=view.token)
        assert status == 200 and doc["ok"] and doc["line"].startswith("arm: ACCEPTED"), doc
        rig.gcs.wait_armed(True, timeout=10.0)
        takeoff = json.dumps({"system": 1, "command": "takeoff", "altitude_m": 1.5}).encode()
        status, doc = view.post(takeoff, token=view.token)
        assert status == 200 and doc["ok"] and doc["line"].startswith("takeoff 1.5 m: ACCEPTED"), doc
        rig.gcs.wait_for("LOCAL_POSITION_NED", lambda m: m.z < -1.2, timeout=60.0, src_component=1)
        for command in ("rtl", "land"):  # the vehicle's answer, as sitl-gcs rtl / land print it
            status, doc = view.post(json.dumps({"system": 1, "command": command}).encode(), token=view.token)
            assert status == 200 and doc["line"].startswith(f"{command}: ACCEPTED"), doc
        rig.gcs.wait_mode(LAND_MODE, timeout=10.0)
    finally:
        code = view.stop()
    assert code == 0, view.proc.tail()

    # the autopilot's .tlog of this flight side by side with itself: a tlog is a run for compare
    rig.stop()
    tlog = rig.tlogs()[0]
    out, err = io.StringIO(), io.StringIO()
    assert main(["compare", str(tlog), str(tlog), "--out", str(tmp_path / "c.html")], out, err) == 0, err.getvalue()
    assert "comparison of 2 runs" in out.getvalue() and "recorded" in (tmp_path / "c.html").read_text()
