"""The in-process runner: closed-loop convergence judged by physics, events, divergence, errors."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.param_table import make_param_store
from gcs_tools.metrics import circle_lag_s, compute_metrics, final_mask
from gcs_tools.runners.inprocess import RunError, run_scenario
from simulator.scenario import load_scenario


def radial_offset_m(radius_m, speed_mps, k_v, k_p):
    """Steady radial offset e of the paper's law on a circle (eq. (9) + eq. (19)-(20), no
    acceleration feed-forward): at speed V on radius r + e the centripetal acceleration
    V^2 / (r + e) must come from k_v k_p e, so e (r + e) = V^2 / (k_v k_p)."""
    c = speed_mps**2 / (k_v * k_p)
    return -radius_m / 2 + math.sqrt(radius_m**2 / 4 + c)


@pytest.fixture(scope="module")
def case1_paper():
    sc = load_scenario("paper-1")
    return sc, run_scenario(sc, "paper")


@pytest.fixture(scope="module")
def case1_free_paper():
    sc = load_scenario("paper-1-free")
    return sc, run_scenario(sc, "paper")


def test_case1_on_the_tether_flies_the_circle_with_a_bounded_lag(case1_paper):
    """On the tether (paper-1) the constraint holds |x| = l_t = r, so eq. (9)'s nearest point is
    the vehicle's own position and v1 = x_d'(t1): the tether carries the centripetal force that
    eq. (20) does not command, and the lag behind x_d(t) stops growing at what the vehicle lost
    spinning up from rest, 1/k_v for a_d = k_v (v1 - v)."""
    sc, log = case1_paper
    m = compute_metrics(log, sc)
    r, w = sc.trajectory.radius_m, sc.trajectory.omega_rad_s
    target = r * w  # 1.571 m/s
    assert not m["diverged"] and len(log) == round(sc.duration_s * 250) + 1
    assert m["path_err_final_m"] < 1e-3 and m["z_err_final_m"] < 1e-3  # on the circle, not near it
    assert m["speed_final_mps"] == pytest.approx(target, rel=0.01)
    fin = final_mask(log.t_s)
    mass = log.mass_true_kg[0]
    assert np.mean(log.tether_tension_n[fin]) == pytest.approx(
        mass * target**2 / sc.environment.tether.length_m, rel=0.05
    )
    p = make_param_store()
    assert m["lag_final_s"] == pytest.approx(1.0 / p["PAP_KV"], rel=0.05)
    lag = circle_lag_s(log.position_ned_m, log.x_desired_ned_m, sc.trajectory)
    half = log.t_s >= 0.5 * sc.duration_s
    assert np.ptp(lag[half]) < 0.01  # bounded: no longer grows
    # nothing turns once the tether makes the centripetal force: R_d ends level, the error -> 0
    assert m["att_err_final_rad"] < 1e-4


def test_case1_free_settles_outside_the_circle_by_the_radial_offset(case1_free_paper):
    sc, log = case1_free_paper
    m = compute_metrics(log, sc)
    r, w = sc.trajectory.radius_m, sc.trajectory.omega_rad_s
    assert not m["diverged"] and len(log) == round(sc.duration_s * 250) + 1
    assert m["speed_final_mps"] == pytest.approx(r * w, rel=0.10)
    # Without feed-forward the law needs a radial error to turn; it settles outside the circle
    # by the offset predicted from its gains (finite eq. (9) gain PAP_KP, the default) at the
    # speed it flies.
    p = make_param_store()
    u = m["speed_final_mps"]
    e = radial_offset_m(r, u, p["PAP_KV"], p["PAP_KP"])
    assert m["radius_final_m"] - r == pytest.approx(e, rel=0.05)
    assert m["path_err_final_m"] == pytest.approx(e, rel=0.05)
    last = log.t_s > 0.8 * sc.duration_s
    rho = np.hypot(log.position_ned_m[last, 0], log.position_ned_m[last, 1])
    assert np.all(rho > r)
    assert m["z_err_final_m"] < 0.05  # holds altitude
    # the nearest-point reference converges to the path, not to the schedule: on the larger
    # radius the vehicle turns at u / (r + e) < w, so its lag behind x_d(t) grows at 1 - u / ((r + e) w)
    lag = circle_lag_s(log.position_ned_m, log.x_desired_ned_m, sc.trajectory)
    half = log.t_s >= 0.5 * sc.duration_s
    slope = np.polyfit(log.t_s[half], lag[half], 1)[0]
    assert slope == pytest.approx(1.0 - u / (m["radius_final_m"] * w), rel=0.10)
    # eq. (15) has no rate feed-forward: following the tilt atan(u^2 / ((r + e) g)) as it turns at
    # u / (r + e) leaves a standing attitude error tilt * rate / k_R
    rate = u / m["radius_final_m"]
    tilt = math.atan(u * rate / 9.81)
    assert m["att_err_final_rad"] == pytest.approx(tilt * rate / p["PAP_KR"], rel=0.10)


def test_case1_log_columns_are_consistent(case1_paper):
    sc, log = case1_paper
    assert np.allclose(np.diff(log.t_s), 1 / 250)
    # x_d(t) is the schedule of eq. (29)
    w = sc.trajectory.omega_rad_s
    xd = 2.0 * np.column_stack([np.cos(w * log.t_s), np.sin(w * log.t_s), 0 * log.t_s])
    assert np.allclose(log.x_desired_ned_m, xd, atol=1e-5)
    # motors: commanded speeds within the vehicle's limits, thrust >= 0 (eq. 7)
    assert np.all(log.motor_speeds_rad_s >= 0) and np.all(log.motor_speeds_rad_s <= 1750.0 + 1e-9)
    assert np.all(log.thrust_n >= 0)
    assert np.all(log.mass_true_kg == 4.0) and np.all(log.tether_tension_n >= 0.0)  # a rope cannot push
    assert log.metadata["realtime_factor"] > 0 and log.metadata["controller"] == "paper"


def test_case1_free_logs_no_tether(case1_free_paper):
    _, log = case1_free_paper
    assert np.all(log.tether_tension_n == 0.0)


def test_case2a_high_speed_converges():
    sc = load_scenario("paper-2a")
    m = compute_metrics(run_scenario(sc, "paper"), sc)
    assert not m["diverged"]
    assert m["speed_final_mps"] == pytest.approx(10.5, rel=0.10)
    assert m["path_err_final_m"] < 0.15
    # the tether carries the centripetal force m V^2 / r = 4 * 10.5^2 / 2 = 220 N (minus thrust's share)
    assert m["tether_tension_max_n"] > 100.0


def test_ideal_wrench_logs_no_motor_speeds_and_may_push():
    sc = load_scenario("paper-3-ideal")
    log = run_scenario(sc, "paper")
    assert np.isnan(log.motor_speeds_rad_s).all()
    assert log.metadata["actuator"] == "ideal-wrench"
    assert compute_metrics(log, sc)["tilt_max_deg"] > 170.0  # starts ~178 deg


def test_mass_event_applies_at_its_time(tmp_path):
    text = Path(load_scenario("paper-1").source).read_text()
    text = text.replace("duration_s: 15.0", "duration_s: 0.4").replace(
        "events: []", "events:\n  - {t_s: 0.1013, mass_kg: 6.0}"
    )
    path = tmp_path / "ev.yaml"
    path.write_text(text)
    log = run_scenario(str(path), "paper")
    # physics 1 kHz: the event lands on the step boundary 0.102 s, inside the control period
    # [0.100, 0.104); the row at 0.100 is before it, the row at 0.104 after it
    t = np.round(log.t_s, 6)
    assert log.mass_true_kg[t == 0.100][0] == 4.0 and log.mass_true_kg[t == 0.104][0] == 6.0


def test_divergence_stops_the_run(tmp_path):
    # Falling at 200 m/s: at most ~3 g of net upward acceleration cannot stop it within 100 m.
    text = (
        Path(load_scenario("paper-3").source)
        .read_text()
        .replace("velocity_ned: [0.0, 0.0, 0.0]", "velocity_ned: [0.0, 0.0, 200.0]")
    )
    path = tmp_path / "fall.yaml"
    path.write_text(text)
    sc = load_scenario(str(path))
    log = run_scenario(sc, "paper")
    assert log.diverged and "100 m" in log.metadata["diverge_reason"]
    assert 0.3 < log.metadata["diverge_t_s"] < 0.6 and log.t_s[-1] < 0.6
    assert compute_metrics(log, sc)["diverged"]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"controller": "nope"}, "unknown controller 'nope'"),
        ({"control_rate_hz": 300.0}, "integer multiple"),
        ({"control_rate_hz": -1.0}, "positive"),
        ({"params": {"NOT_A_PARAM": 1.0}}, "NOT_A_PARAM"),
        ({"params": {"PAP_KV": -5.0}}, "PAP_KV"),
    ],
)
def test_bad_setup_is_rejected_before_running(kwargs, match):
    with pytest.raises(RunError, match=match):
        run_scenario("paper-1", **kwargs)


def test_param_override_reaches_the_controller():
    sc = load_scenario("paper-1-free")  # untethered: the gain decides the distance to the path
    short = dataclasses.replace(sc, duration_s=4.0)
    base = compute_metrics(run_scenario(short, "paper"), short)
    stiff = compute_metrics(run_scenario(short, "paper", params={"PAP_KP": 4.0}), short)
    # a stiffer eq. (9) gain pulls the vehicle closer to the path
    assert stiff["path_err_final_m"] < base["path_err_final_m"]


def test_the_demo_lag_past_half_a_period_is_reported_as_a_lag():
    """Issue 26 row 8: on paper-2c (period 2 pi / 5.25 = 1.197 s) the paper's law trails x_d(t) by
    more than half a period; lag_final_s used to wrap it to -0.56 s. The independent oracle: the
    time shift tau that best lays the vehicle's last 20 % onto the schedule, x(t) ~ x_d(t - tau),
    searched over a whole period (distance in the horizontal plane, up to the radius offset)."""
    sc = load_scenario("paper-2c")
    log = run_scenario(sc, "paper")
    m = compute_metrics(log, sc)
    tr = sc.trajectory
    period = 2 * math.pi / abs(tr.omega_rad_s)
    fin = final_mask(log.t_s)
    t, x = log.t_s[fin], log.position_ned_m[fin]
    c = tr.center_ned_m
    phase = np.arctan2(x[:, 1] - c[1], x[:, 0] - c[0])  # x_d(t) has phase w t about c
    taus = np.arange(0.0, period, 1e-3)
    cost = [np.mean(1.0 - np.cos(phase - tr.omega_rad_s * (t - tau))) for tau in taus]
    best = float(taus[int(np.argmin(cost))])
    assert best > period / 2  # the situation of the issue: more than half a period behind
    assert m["lag_final_s"] == pytest.approx(best, abs=0.01)
