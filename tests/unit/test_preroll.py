"""The pre-roll (scenario key ``preroll_s``): the session holds the vehicle at rest with its
sensors running and pauses itself at the end; the in-process runner arms only there, after the
estimator has converged, and the scenario's clock (log, events, trajectory) starts there; the
in-process HIL_GPS path (the simulator's HIL_GPS, rounded as on the wire, through the node's own
decoder); the EST_* matched to the scenario's sensors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

import simulator.hil_values as hv
from autopilot.mavlink.hil import HilDecoder
from gcs_tools.estimator_match import NOISE_FLOOR, estimator_params, magnetic_field_params
from gcs_tools.runners.inprocess import InMemoryHil, RunError, prepare, preroll, run_scenario
from simulator.scenario import DEFAULT_PREROLL_S, ScenarioError, load_scenario
from simulator.sensors.params import REALISTIC
from simulator.session import create_session
from sitl_common.geodesy import DEFAULT_HOME, earth_field_ned_gauss
from sitl_common.hil import SIM_COMPONENT_ID, codecs
from sitl_common.vehicle_config import load_vehicle

G = 9.81  # the vehicle file's gravity


def _scenario(tmp_path, **extra):
    data = {
        "duration_s": 1.0,
        "initial": {"position_ned": [2.0, 0.0, -1.0]},
        "trajectory": {"type": "hold", "position_ned": [2.0, 0.0, -1.0]},
        **extra,
    }
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def test_preroll_key_defaults_and_validation(tmp_path):
    assert _scenario(tmp_path).preroll_s == 0.0  # truth runs: no pre-roll, as before
    assert _scenario(tmp_path, estimator="ekf").preroll_s == DEFAULT_PREROLL_S
    assert _scenario(tmp_path, estimator="ekf", preroll_s=0).preroll_s == 0.0
    assert _scenario(tmp_path, preroll_s=2.5).preroll_s == 2.5
    assert load_scenario("paper-2a").preroll_s == 0.0 and load_scenario("paper-2a-realistic").preroll_s == 5.0
    for bad, why in ((-1.0, "preroll_s"), (61.0, "preroll_s"), ("soon", "preroll_s"), (math.nan, "preroll_s")):
        with pytest.raises(ScenarioError, match=why):
            _scenario(tmp_path, preroll_s=bad)
    with pytest.raises(ScenarioError, match="preroll_s: a pre-roll holds the vehicle at rest"):
        _scenario(tmp_path, preroll_s=1.0, initial={"position_ned": [0, 0, 0], "velocity_ned": [1.0, 0, 0]})


def test_session_holds_at_rest_then_pauses_and_events_move(tmp_path):
    sc = _scenario(tmp_path, preroll_s=0.51, events=[{"t_s": 0.2, "mass_kg": 5.0}])
    session = create_session(load_vehicle(), sc)
    assert session.hold_end_s == pytest.approx(0.512)  # on the 4 ms exchange grid
    m0 = session.measure()
    mass0 = m0.mass_kg
    n = 0
    while session.advance():
        n += 1
        m = session.measure()
        assert np.array_equal(m.position_ned_m, m0.position_ned_m) and not np.any(m.velocity_ned_m_s)
        assert m.accel_frd_m_s2 == pytest.approx((0.0, 0.0, -G), abs=1e-9)  # held: the IMU feels -g
    assert n == 128 and session.paused and not session.holding and session.t_s == pytest.approx(0.512)
    assert any("pre-roll done" in text for text in session.messages)
    session.set_paused(False)
    for _ in range(49):  # the event is at scenario time 0.2 s: simulated 0.512 + 0.2 s
        session.advance()
    assert session.measure().mass_kg == mass0 and session.t_s == pytest.approx(0.708)
    session.advance()
    assert session.measure().mass_kg == 5.0
    assert not np.array_equal(session.measure().position_ned_m, m0.position_ned_m)  # it falls: motors off


def test_in_process_hil_gps_is_the_nodes_path():
    """InMemoryHil hands the HIL_GPS values, rounded as on the wire, to the decoder exactly as a
    decoded HIL_GPS frame: the same sample; one per time_usec; none when not estimating."""
    session = create_session(load_vehicle(), None, sensors=dict(REALISTIC))
    meas = session.measure()
    assert meas.gps is not None  # a fix is due at t = 0
    hil = InMemoryHil(estimating=True)
    hil.state(meas)
    hil.state(meas)  # a re-sent exchange: the same fix again
    (sample,) = hil.decoder.pop_gps()
    codec = codecs(1, SIM_COMPONENT_ID)["HIL_GPS"]
    from pymavlink.dialects.v20 import common as mavlink2

    frame = codec.pack(0, *hv.gps_values(meas.time_usec, meas.gps))
    (msg,) = [m for m in mavlink2.MAVLink(None).parse_buffer(frame) or []]
    node_side = HilDecoder()
    assert node_side.gps(msg)
    assert node_side.pop_gps() == [sample]
    assert sample.fix and np.linalg.norm(np.subtract(sample.position_ned_m, meas.position_ned_m)) < 5.0
    quiet = InMemoryHil(estimating=False)
    quiet.state(meas)
    assert quiet.decoder.pop_gps() == () and quiet.decoder.gps_dropped == 0


def test_estimator_params_match_the_sensors():
    p2a = load_scenario("paper-2a-realistic")
    est = estimator_params(p2a)
    assert est["EST_GPS_DELAY"] == REALISTIC["SIM_GPS_LAG_MS"] == 100.0
    n, e, d = earth_field_ned_gauss(*DEFAULT_HOME[:2])
    assert (
        est["EST_MAG_DECL"] == pytest.approx(math.atan2(e, n), rel=1e-7) and est["EST_MAG_DECL"] < -0.2
    )  # a dipole: -14 deg
    assert est["EST_MAG_INCL"] == pytest.approx(math.atan2(d, math.hypot(n, e)), rel=1e-7)
    assert est["EST_ACC_BIAS_RW"] == pytest.approx(REALISTIC["SIM_ACC_BIAS_RW"], rel=1e-7)  # above the floor
    assert est["EST_GYR_NOISE"] == pytest.approx(NOISE_FLOOR["EST_GYR_NOISE"], rel=1e-7)  # below it: the floor
    assert estimator_params(load_scenario("paper-2a")) == {}
    assert magnetic_field_params() == pytest.approx({k: est[k] for k in ("EST_MAG_DECL", "EST_MAG_INCL")}, rel=1e-7)


def _ekf(tmp_path, preroll_s=1.0, **extra):
    return _scenario(tmp_path, estimator="ekf", sensors={"base": "realistic", "seed": 4}, preroll_s=preroll_s, **extra)


def test_arms_only_after_convergence_and_the_clock_starts_after_the_preroll(tmp_path):
    sc = _ekf(tmp_path, events=[{"t_s": 0.5, "failure": {"unit": "gps", "type": "off"}}])
    vehicle = load_vehicle()
    session, ap = prepare(sc, "lee", 250.0, 1000.0, None, vehicle)
    hil = InMemoryHil(estimating=True)
    ap.commander.set_sim_link(True)
    for _ in range(3):  # 12 ms in: aligned at most, far from converged; arming now would be denied
        t_us, state, acc = hil.state(session.measure())
        ap.hil_sensor(t_us, state, t_us * 1e-6, acc, hil.decoder)
        session.advance()
    assert ap.estimator_blocker(ap.now_s) is not None
    preroll(session, ap, hil)
    assert session.paused and not ap.commander.armed and ap.estimator_blocker(ap.now_s) is None
    log = run_scenario(sc, "lee")
    assert log.metadata["preroll_s"] == 1.0 and not log.diverged
    assert log.t_s[0] == 0.0 and log.t_s[-1] == pytest.approx(1.0)
    assert log.metadata["injections"] == [[pytest.approx(0.5), "gps all off"]]  # the scenario's time
    assert np.linalg.norm(log.position_ned_m[-1] - [2.0, 0.0, -1.0]) < 0.3  # held its point on the estimate
    assert "est_position_ned_m" in log.columns and np.isfinite(log.columns["est_nees_pv"]).all()


def test_never_converging_estimator_names_its_reason(tmp_path):
    with pytest.raises(RunError, match=r"after a pre-roll of 1 s: arming denied: estimator not converged: no 3D GPS"):
        run_scenario(_scenario(tmp_path, estimator="ekf", sensors={"gps": False}, preroll_s=1.0), "paper")
    with pytest.raises(RunError, match=r"after a pre-roll of 1 s: .*pos_m std"):
        run_scenario(_ekf(tmp_path), "paper", params={"EST_ARM_POS": 0.01})
