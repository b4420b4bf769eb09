"""The hand-run ``sitl-gcs`` pieces without sockets: the circle's run-out, the simulator's pause
lease, the pause guard on every way out, the one-shot commands' parsing and one-line results,
goto's NED -> latitude / longitude, the default centre, error prefixes, plot's default."""

from __future__ import annotations

import io
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gcs_tools.circle_path import RUNOUT_DECEL_M_S2, circle_path
from gcs_tools.cli import main
from gcs_tools.commands import _actions, goto, mode, plot
from gcs_tools.commands.circle import default_center
from gcs_tools.link import LinkError, mavlink2
from gcs_tools.link.flight import SimulatorPause
from gcs_tools.link.tables import StatusTexts
from simulator.pause_lease import PauseLease
from sitl_common import px4
from sitl_common.geodesy import LocalTangentPlane

pytestmark = pytest.mark.unit


# ------------------------------------------------------------------ the circle's end
def test_circle_runs_out_to_rest_on_the_circle_without_jumps():
    r, w, c = 2.0, 1.0, np.array([1.0, -2.0, -3.0])
    path = circle_path(r, w, c, duration_s=4.0, sample_dt_s=0.005)
    t, p, v, a = path.t_s, path.position_ned_m, path.velocity_ned_m_s, path.acceleration_ned_m_s2
    assert np.all(np.diff(t) > 0)
    # every sample on the circle, at the centre's altitude
    assert np.allclose(np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]), r) and np.allclose(p[:, 2], c[2])
    on = t <= 4.0
    assert np.allclose(np.linalg.norm(v[on], axis=1), r * w)  # the circle itself is unchanged
    # the run-out: speed falls continuously to 0, the tangential deceleration stays bounded
    speed = np.linalg.norm(v, axis=1)
    assert np.max(np.abs(np.diff(speed))) < 0.01
    assert speed[-1] == 0.0 and np.all(speed[t >= path.stop_s] == 0.0)
    tangential = np.gradient(speed, t)
    assert np.min(tangential) > -RUNOUT_DECEL_M_S2 * 1.02
    # consistent feed-forward: velocity is the derivative of position, acceleration of velocity
    assert np.allclose(np.gradient(p, t, axis=0)[5:-5], v[5:-5], atol=0.02)
    ok = (t > 0.05) & (t < path.stop_s - 0.05)
    assert np.allclose(np.gradient(v, t, axis=0)[ok], a[ok], atol=0.05)
    # dwell at the end point: the autopilot's hold at the last sample is where the path stopped
    assert path.end_s - path.stop_s == pytest.approx(2.0)
    assert np.allclose(p[t >= path.stop_s], path.end_point_ned_m)
    assert len(path.trajectory()) == len(t)


def test_default_centre_uses_the_landed_state():
    lp = SimpleNamespace(x=1.0, y=2.0, z=-3.0)
    assert default_center(lp, in_air=True)[0] == (1.0, 2.0, -3.0)  # hovering: here, this altitude
    assert default_center(lp, in_air=False)[0] == (1.0, 2.0, -5.5)  # landed: the take-off altitude


# ------------------------------------------------------------------ the simulator's pause lease
def test_pause_lease_expires_only_for_a_heartbeating_owner_that_fell_silent():
    lease = PauseLease(lease_s=3.0)
    lease.heartbeat((255, 190), 10.0)
    lease.paused_by((255, 190), 10.5)
    assert not lease.expired(12.9)
    lease.heartbeat((255, 200), 13.5)  # someone else heartbeating does not keep it
    assert lease.expired(13.1)
    lease.heartbeat((255, 190), 13.2)
    assert not lease.expired(16.0) and lease.expired(16.3)
    lease.release()
    assert not lease.expired(100.0)
    # a client that never heartbeats (a bare script) keeps its pause
    lease.paused_by((255, 191), 0.0)
    assert not lease.expired(1e6)
    # a heartbeat from long before the pause proves nothing; one right after starts the lease
    lease.heartbeat((1, 42), 0.0)
    lease.paused_by((1, 42), 50.0)
    assert not lease.expired(60.0)
    lease.heartbeat((1, 42), 61.0)
    assert lease.expired(64.5)


def test_pause_lease_table_is_bounded():
    lease = PauseLease(max_stations=4)
    for i in range(100):
        lease.heartbeat((255, i), float(i))
    assert len(lease._heard) == 4


# ------------------------------------------------------------------ the pause guard
class FakeLink:
    """What the one-shot commands and the pause guard use of a GcsLink."""

    autopilot, simulator = (1, 1), (1, 25)  # system 1's components

    def __init__(self, result=mavlink2.MAV_RESULT_ACCEPTED, texts=(), pause_fails=False):
        self.sent = []
        self.result = result
        self.texts = list(texts)
        self.statustexts = StatusTexts()
        self.pause_fails = pause_fails

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def command_long(self, command, params=(), *, target=(1, 1), check=True, **kw):
        self.sent.append((command, tuple(params), target))
        if command == mavlink2.MAV_CMD_DO_PAUSE_CONTINUE and self.pause_fails:
            raise LinkError("no COMMAND_ACK")
        for comp, text in self.texts:
            self.statustexts.add(comp, 4, text, 0)
        return self.result

    def pause_simulator(self, paused, **kw):
        return self.command_long(mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, (0 if paused else 1,), target=(1, 25))

    def pump(self, duration_s=0.0):
        return 0

    def get(self, *a):
        return None

    def wait_for(self, predicate, timeout_s, what):
        raise LinkError(f"no {what}")  # this fake sends no telemetry


@pytest.mark.parametrize("exc", [RuntimeError("upload failed"), KeyboardInterrupt()])
def test_a_pause_is_released_when_the_block_fails_or_is_interrupted(exc):
    link = FakeLink()
    with pytest.raises(type(exc)):
        with SimulatorPause(link) as pause:
            assert pause.paused
            raise exc
    assert [p for c, p, _ in link.sent] == [(0,), (1,)]


def test_a_pause_is_released_once_and_an_unacknowledged_one_is_released_anyway():
    link = FakeLink()
    with SimulatorPause(link) as pause:
        pause.resume()
    assert [p for c, p, _ in link.sent] == [(0,), (1,)]
    link = FakeLink(pause_fails=True)  # the pause may have landed though its ACK got lost
    with SimulatorPause(link) as pause:
        assert not pause.paused
    assert [p for c, p, _ in link.sent] == [(0,), (1,)]


# ------------------------------------------------------------------ one-shot commands
def _one_shot(monkeypatch, argv, link):
    monkeypatch.setattr(_actions, "open_link", lambda args, name, err: link)
    out, err = io.StringIO(), io.StringIO()
    code = main(argv, out=out, err=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize(
    "argv, command, params",
    [
        (["arm"], mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0)),
        (["arm", "--force"], mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1, px4.FORCE_ARM_MAGIC)),
        (["disarm"], mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (0, 0)),
        (["rtl"], mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, ()),
        (["mode", "hold"], mavlink2.MAV_CMD_DO_SET_MODE, (1, px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LOITER)),
        (["mode", "OFFBOARD"], mavlink2.MAV_CMD_DO_SET_MODE, (1, px4.PX4_MAIN_OFFBOARD, 0)),
        (["resume"], mavlink2.MAV_CMD_DO_PAUSE_CONTINUE, (1,)),
    ],
)
def test_one_shot_commands_send_what_they_say(monkeypatch, argv, command, params):
    link = FakeLink()
    code, out, err = _one_shot(monkeypatch, argv, link)
    assert code == 0, err
    assert link.sent[-1][0] == command and link.sent[-1][1] == params
    assert out.count("\n") == 1 and ": ACCEPTED" in out


def test_an_unsupported_command_prints_the_result_and_the_reason(monkeypatch):
    link = FakeLink(
        result=mavlink2.MAV_RESULT_UNSUPPORTED,
        texts=[(1, "command 20 not supported"), (1, "gcs link: new peer 255/190")],
    )
    code, out, err = _one_shot(monkeypatch, ["rtl"], link)
    assert code == 1
    assert out == "rtl: UNSUPPORTED (command 20 not supported)\n"  # the link notice is not a reason


def test_takeoff_arms_first_when_disarmed(monkeypatch):
    link = FakeLink()
    code, out, _ = _one_shot(monkeypatch, ["takeoff", "3", "--no-wait"], link)
    assert code == 0 and out == "takeoff 3 m: ACCEPTED\n"
    assert [c for c, _, _ in link.sent] == [mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, mavlink2.MAV_CMD_NAV_TAKEOFF]
    assert link.sent[1][1][6] == 3.0


def test_unknown_mode_is_a_usage_error_listing_the_names():
    with pytest.raises(ValueError, match="offboard, hold"):
        mode.mode_of("sport")
    assert mode.mode_of("AUTO.LOITER") == (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LOITER)


def test_goto_converts_local_ned_through_the_home_position():
    ltp = LocalTangentPlane.at((47.397742, 8.545594, 488.0))
    home_ned = (12.0, -7.0, -0.4)  # home is not the origin
    lat, lon, alt = ltp.to_geodetic(*home_ned)
    home = SimpleNamespace(
        latitude=round(lat * 1e7), longitude=round(lon * 1e7), altitude=round(alt * 1e3), x=home_ned[0],
        y=home_ned[1], z=home_ned[2],
    )  # fmt: skip
    origin = goto.origin_of(home)
    want = ltp.to_geodetic(30.0, 40.0, -3.0)
    got = origin.to_geodetic(30.0, 40.0, -3.0)
    north_err = math.radians(got[0] - want[0]) * 6378137.0
    east_err = math.radians(got[1] - want[1]) * 6378137.0 * math.cos(math.radians(want[0]))
    assert abs(north_err) < 0.02 and abs(east_err) < 0.02 and got[2] == pytest.approx(want[2], abs=1e-3)


def test_parse_errors_carry_the_command_in_their_prefix():
    out, err = io.StringIO(), io.StringIO()
    assert main(["circle", "--radius", "0", "--omega", "1"], out=out, err=err) == 2
    assert err.getvalue().startswith("sitl-gcs circle: error: ") and "positive number" in err.getvalue()
    err = io.StringIO()
    assert main(["param", "set", "X"], out=out, err=err) == 2
    assert err.getvalue().startswith("sitl-gcs param set: error: ")


def test_help_has_no_rst_markup(capsys):
    assert main(["record", "--help"]) == 0
    assert "``" not in capsys.readouterr().out


def test_plot_default_directory_is_beside_the_log():
    assert plot.default_out(Path("logs/run.tlog")) == Path("logs/run_report")


def test_telemetry_shows_a_paused_simulator_from_its_heartbeat():
    from gcs_tools.commands.telemetry import status_line

    hb = SimpleNamespace(system_status=mavlink2.MAV_STATE_STANDBY)
    link = SimpleNamespace(
        get=lambda t, c: hb if (t, c) == ("HEARTBEAT", (1, 25)) else None,
        _sim_hb_wall=100.0,
        autopilot=(1, 1),
        simulator=(1, 25),
    )
    assert status_line(link, now_s=101.0).startswith("PAUSED")
    hb.system_status = mavlink2.MAV_STATE_ACTIVE
    assert "PAUSED" not in status_line(link, now_s=101.0)
    assert status_line(link, now_s=110.0).startswith("NO SIM")


class FakeParamLink(FakeLink):
    """Parameters 'A' = 1 (int), 'B' = 0.5 (float); 'A' refuses changes with a reason."""

    def __init__(self):
        super().__init__()
        self.handlers, self.t = [], 0.0
        self.mav = SimpleNamespace(
            param_request_list_encode=lambda s, c: ("list", s, c),
            param_request_read_encode=lambda s, c, n, i: ("read", i),
        )
        self.queue = []

    def clock(self):
        return self.t

    def _send(self, msg):
        if msg[0] == "list":
            for i, (name, v, ptype) in enumerate((("A", 1.0, 9), ("B", 0.5, 9))):
                self.queue.append(
                    SimpleNamespace(
                        get_type=lambda: "PARAM_VALUE", get_srcSystem=lambda: 1, get_srcComponent=lambda: 1,
                        param_count=2, param_index=i, param_id=name, param_value=v, param_type=ptype,
                    )
                )  # fmt: skip

    def pump(self, duration_s=0.0):
        self.t += duration_s
        while self.queue:
            m = self.queue.pop(0)
            for h in list(self.handlers):
                h(m)
        return 0

    def param_get(self, name, target=(1, 1), **kw):
        return {"A": 1.0, "B": 0.5, "SIM_MASS": 4.0}[name]

    def param_set(self, name, value, target=(1, 1), **kw):
        if name == "A":
            raise LinkError(f"parameter A = {value:g} rejected (still 1): A changes only when not flying")
        return float(value)


@pytest.mark.parametrize(
    "argv, code, out",
    [
        (["param", "get", "b"], 0, "B = 0.5\n"),
        (["param", "get", "SIM_MASS"], 0, "SIM_MASS = 4\n"),
        (["param", "set", "B", "0.25"], 0, "B = 0.25\n"),
        (["param", "set", "A", "2"], 1, "parameter A = 2 rejected (still 1): A changes only when not flying\n"),
        (["param", "list"], 0, "A = 1\nB = 0.5\n"),
    ],
)
def test_param_get_set_list(monkeypatch, argv, code, out):
    from gcs_tools.commands import param

    link = FakeParamLink()
    monkeypatch.setattr(param, "open_link", lambda args, name, err: link)
    o, e = io.StringIO(), io.StringIO()
    assert main(argv, out=o, err=e) == code, e.getvalue()
    assert o.getvalue() == out
