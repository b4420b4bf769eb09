"""Metrics and claims on synthetic run logs whose answers are known in closed form."""

import math

import numpy as np
import pytest

from autopilot.param_table import make_param_store
from gcs_tools.claims import evaluate_claims, evaluate_comparisons
from gcs_tools.metrics import (
    circle_lag_s,
    compute_metrics,
    final_mask,
    path_distance_m,
    settle_time,
    tilt_rad,
)
from gcs_tools.run_log import COLUMNS, RunLog, RunLogBuilder, RunLogError
from simulator.scenario import load_scenario

R, W = 2.0, math.pi / 4  # paper case 1, eq. (29)


def make_log(t, x, xd=None, v=None, att=None, q=None, thrust=None, mass=None, **meta):
    n = len(t)
    cols = {name: np.zeros((n,) + shape) for name, shape in COLUMNS.items()}
    cols["t_s"] = np.asarray(t, float)
    cols["position_ned_m"] = np.asarray(x, float)
    cols["x_desired_ned_m"] = np.asarray(x if xd is None else xd, float)
    if v is not None:
        cols["velocity_ned_m_s"] = np.asarray(v, float)
    cols["q_wxyz"][:, 0] = 1.0
    if q is not None:
        cols["q_wxyz"] = np.asarray(q, float)
    if att is not None:
        cols["att_err_rad"] = np.asarray(att, float)
    cols["thrust_n"][:] = 39.24 if thrust is None else thrust
    cols["mass_true_kg"][:] = 4.0 if mass is None else mass
    cols["motor_speeds_rad_s"][:] = np.nan
    return RunLog(cols, {"scenario": "paper-1", "controller": "paper", **meta})


def circle(t, radius=R, omega=W, phase_lag_s=0.0, dz=0.0):
    ph = omega * (np.asarray(t) - phase_lag_s)
    x = np.column_stack([radius * np.cos(ph), radius * np.sin(ph), np.full(len(ph), dz)])
    v = np.column_stack([-radius * omega * np.sin(ph), radius * omega * np.cos(ph), np.zeros(len(ph))])
    return x, v


@pytest.fixture(scope="module")
def case1():
    return load_scenario("paper-1")


def test_settle_time_logic():
    t = np.arange(10.0)
    err = np.array([5, 4, 3, 0.5, 2, 0.4, 0.3, 0.2, 0.1, 0.0])
    assert settle_time(t, err, 1.0) == 5.0  # after the last excursion at t = 4
    assert settle_time(t, err, 10.0) == 0.0  # always inside
    assert settle_time(t, np.r_[err[:-1], 3.0], 1.0) is None  # outside at the end
    assert settle_time(t, np.r_[err[:6], np.nan, err[7:]], 1.0) == 7.0  # NaN counts as outside
    assert settle_time(np.array([]), np.array([]), 1.0) is None


def test_final_mask_is_last_fifth():
    t = np.linspace(0.0, 10.0, 101)
    m = final_mask(t)
    assert t[m].min() == pytest.approx(8.0) and m[-1] and m.sum() == 21


def test_perfect_circle_has_zero_errors(case1):
    t = np.linspace(0.0, 15.0, 3751)
    x, v = circle(t)
    m = compute_metrics(make_log(t, x, x, v), case1)
    assert m["path_err_final_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["track_err_final_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["speed_final_mps"] == pytest.approx(R * W)
    assert m["speed_target_mps"] == pytest.approx(R * W)
    assert m["lag_final_s"] == pytest.approx(0.0, abs=1e-9)
    assert m["pos_settle_s"] == 0.0 and m["speed_settle_s"] == 0.0
    assert not m["diverged"]


def test_constant_offsets_are_measured(case1):
    t = np.linspace(0.0, 15.0, 3751)
    xd, v = circle(t)
    # 0.3 m outside the circle, radially, and 0.1 m low (z down): path error sqrt(0.3^2 + 0.1^2)
    x, _ = circle(t, radius=R + 0.3, dz=0.1)
    m = compute_metrics(make_log(t, x, xd, v), case1)
    assert m["path_err_final_m"] == pytest.approx(math.hypot(0.3, 0.1), rel=1e-9)
    assert m["track_err_final_m"] == pytest.approx(math.hypot(0.3, 0.1), rel=1e-9)
    assert m["z_err_final_m"] == pytest.approx(0.1) and m["z_err_peak_m"] == pytest.approx(0.1)
    assert m["z_settle_s"] is None and m["pos_settle_s"] is None


def test_lag_behind_the_schedule(case1):
    t = np.linspace(0.0, 15.0, 3751)
    xd, _ = circle(t)
    x, v = circle(t, phase_lag_s=0.7)
    m = compute_metrics(make_log(t, x, xd, v), case1)
    assert m["path_err_final_m"] == pytest.approx(0.0, abs=1e-12)  # on the path ...
    assert m["lag_final_s"] == pytest.approx(0.7, rel=1e-9)  # ... but 0.7 s behind
    chord = 2 * R * math.sin(W * 0.7 / 2)
    assert m["track_err_final_m"] == pytest.approx(chord, rel=1e-9)
    assert circle_lag_s(x, xd, case1.trajectory)[-1] == pytest.approx(0.7)


def test_lag_past_half_a_period_is_not_wrapped():
    """Issue 26: on paper-2c's 1.2 s period the demo's vehicle trailed x_d(t) by 0.633 s and the
    metric said -0.56 s (the phase difference wrapped into (-pi, pi]). Here the vehicle starts on
    x_d(0) and falls behind at 0.1 s per second to 0.8 of a period, then keeps that lag."""
    sc = load_scenario("paper-2c")
    r, w = sc.trajectory.radius_m, sc.trajectory.omega_rad_s
    period = 2 * math.pi / abs(w)
    t = np.linspace(0.0, sc.duration_s, 5001)
    lag_true = np.minimum(0.1 * t, 0.8 * period)
    assert 0.1 * t[-1] * 0.8 > 0.8 * period  # the plateau fills the last 20 %
    xd = np.column_stack([r * np.cos(w * t), r * np.sin(w * t), np.full(len(t), -3.0)])
    x = np.column_stack([r * np.cos(w * (t - lag_true)), r * np.sin(w * (t - lag_true)), np.full(len(t), -3.0)])
    lag = circle_lag_s(x, xd, sc.trajectory)
    np.testing.assert_allclose(lag, lag_true, atol=1e-9)
    m = compute_metrics(make_log(t, x, xd), sc)
    assert m["lag_final_s"] == pytest.approx(0.8 * period, rel=1e-9)  # not 0.8 T - T = -0.24 s
    x[100, 0] = np.nan  # one undefined row is NaN and does not break the rest
    lag = circle_lag_s(x, xd, sc.trajectory)
    assert np.isnan(lag[100]) and np.nanmax(np.abs(lag - lag_true)) < 1e-9


def test_hold_point_distance_and_tilt():
    flip = load_scenario("paper-3")
    x = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]])
    assert path_distance_m(x, flip.trajectory).tolist() == pytest.approx([0.0, 5.0])
    # 90 deg about x, and upside down (180 deg about x)
    q = np.array([[math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0], [0.0, 1.0, 0.0, 0.0]])
    assert np.degrees(tilt_rad(q)).tolist() == pytest.approx([90.0, 180.0])


def test_attitude_settle_and_overshoot():
    flip = load_scenario("paper-3")
    t = np.linspace(0.0, 10.0, 1001)
    att = 3.0 * np.exp(-t / 0.5)  # < 0.1 after 0.5 ln 30 = 1.70 s
    err = 0.2 * t * np.exp(1.0 - t)  # peak 0.2 m at t = 1 s, then decays
    x = np.column_stack([np.zeros_like(t), np.zeros_like(t), err])
    m = compute_metrics(make_log(t, x, np.zeros_like(x), att=att), flip)
    assert m["att_err_settle_s"] == pytest.approx(0.5 * math.log(30.0), abs=0.011)
    assert m["att_err_settle_0p01_s"] == pytest.approx(0.5 * math.log(300.0), abs=0.011)
    assert m["pos_err_peak_m"] == pytest.approx(0.2, rel=1e-3)
    # 0.2 t e^(1-t) = 0.05 after the peak: solve numerically, the metric must match to a sample
    tt = t[t > 1.0]
    expect = tt[np.flatnonzero(0.2 * tt * np.exp(1.0 - tt) < 0.05)[0]]
    assert m["pos_settle_s"] == pytest.approx(expect, abs=0.011)


def test_divergence_detected_from_columns(case1):
    t = np.linspace(0.0, 1.0, 11)
    x = np.zeros((11, 3))
    x[7:, 2] = 150.0
    m = compute_metrics(make_log(t, x, np.zeros_like(x)), case1)
    assert m["diverged"] and m["diverge_t_s"] == pytest.approx(0.7)


def test_event_metrics_on_a_mass_step():
    sc = load_scenario("paper-2c")  # mass 4 -> 6 kg at 5 s
    t = np.linspace(0.0, 15.0, 1501)
    xd, v = circle(t, omega=5.25)
    z = np.where(t >= 5.0, 0.15 * (1 - np.exp(-(t - 5.0))), 0.0)
    x = xd.copy()
    x[:, 2] = z
    mass = np.where(t >= 5.0, 6.0, 4.0)
    m = compute_metrics(make_log(t, x, xd, v, mass=mass, scenario="paper-2c"), sc)
    assert m["event_t_s"] == 5.0 and m["mass_before_event_kg"] == 4.0 and m["mass_after_event_kg"] == 6.0
    assert m["z_err_after_event_peak_m"] == pytest.approx(0.15, rel=1e-3)
    assert m["speed_before_event_mps"] == pytest.approx(10.5) and m["speed_after_event_mps"] == pytest.approx(10.5)
    claims = {c.id: c for c in evaluate_claims(sc, "paper", m)}
    assert claims["case2c.z_0p2"].holds and claims["case2c.speed_unaffected"].holds
    # through MAVLink the truth stream starts a row late and may miss rows: the masses are the
    # first / last samples that are known, never NaN
    mass[0] = mass[499] = mass[-1] = math.nan
    m = compute_metrics(make_log(t, x, xd, v, mass=mass, scenario="paper-2c"), sc)
    assert m["mass_initial_kg"] == 4.0 and m["mass_before_event_kg"] == 4.0 and m["mass_after_event_kg"] == 6.0


def test_run_log_validation_and_builder():
    b = RunLogBuilder(capacity=2, n_motors=4, metadata={"scenario": "x"})
    for i in range(5):  # grows past the capacity
        b.append(t_s=0.1 * i, position_ned_m=[i, 0, 0], motor_speeds_rad_s=[1, 2, 3, 4])
    log = b.build(controller="pid")
    assert len(log) == 5 and log.position_ned_m[4, 0] == 4 and log.metadata["controller"] == "pid"
    assert np.isnan(log.att_err_rad).all()  # never appended -> NaN
    with pytest.raises(RunLogError, match="unknown run log column"):
        b.append(t_s=1.0, not_a_column=1)
    cols = dict(log.columns)
    cols["t_s"] = cols["t_s"][::-1].copy()
    with pytest.raises(RunLogError, match="strictly increasing"):
        RunLog(cols)
    del cols["thrust_n"]
    with pytest.raises(RunLogError, match="lacks columns: thrust_n"):
        RunLog(cols)


def test_claims_fail_with_measured_reasons_and_diverged_runs_fail_all():
    sc = load_scenario("paper-2b")
    m = {k: None for k in ("att_err_final_max_rad", "path_err_final_m", "diverge_t_s")}
    m.update(
        diverged=False, speed_final_mps=10.2, att_err_final_max_rad=0.02, path_err_final_m=0.01, mass_initial_kg=4.0
    )
    claims = {c.id: c for c in evaluate_claims(sc, "paper", m)}
    speed = claims["case2b.speed_7_8"]
    assert speed.holds is False and speed.measured == 10.2
    drag = 0.172 * 10.2 + 0.0025 * 10.2**2  # eq. (4) with eq. (31) at the measured speed
    assert f"{drag:.2f} N" in speed.reason
    assert claims["case2b.att_amp_0p1"].holds and claims["case2b.follows_path"].holds
    m7 = dict(m, speed_final_mps=7.5)
    assert {c.id: c for c in evaluate_claims(sc, "paper", m7)}["case2b.speed_7_8"].holds
    dead = dict(m, diverged=True, diverge_t_s=1.5)
    out = evaluate_claims(sc, "paper", dead)
    assert out and all(c.holds is False and "diverged" in c.reason for c in out)
    assert evaluate_claims(sc, "pid", m) == []  # the paper says nothing about PID in case 2


def test_comparisons_rank_controllers():
    base = dict(
        diverged=False,
        z_settle_s=1.0,
        lag_final_s=0.5,
        speed_settle_s=2.0,
        speed_final_mps=1.57,
        speed_target_mps=1.5708,
        speed_std_final_mps=0.01,
        att_err_total_variation_rad=1.0,
        pos_settle_s=1.0,
        pos_err_peak_m=0.05,
    )
    worse = dict(
        base,
        z_settle_s=None,
        lag_final_s=0.9,
        speed_settle_s=4.0,
        speed_final_mps=1.4,
        speed_std_final_mps=0.05,
        att_err_total_variation_rad=2.0,
        pos_settle_s=6.0,
        pos_err_peak_m=0.1,
    )
    runs = {
        ("paper-1", "paper"): base,
        ("paper-1", "pid"): worse,
        ("paper-1", "lee"): worse,
        ("paper-1-free", "paper"): base,
        ("paper-1-free", "pid"): worse,
        ("paper-1-free", "lee"): worse,
        ("paper-3", "paper"): base,
        ("paper-3", "lee"): worse,
    }
    out = evaluate_comparisons(runs)
    assert out and all(c.holds for c in out)
    # case 1 is compared on the tether and without it, under distinct ids
    ids = [c.id for c in out]
    assert len(ids) == len(set(ids))
    tethered = {c.id.split(".", 1)[1] for c in out if c.scenario == "paper-1"}
    free = {c.id.split(".", 1)[1] for c in out if c.scenario == "paper-1-free"}
    assert tethered and tethered == free
    flipped = {k: (worse if k[1] == "paper" else base) for k in runs}
    assert not any(c.holds for c in evaluate_comparisons(flipped))


@pytest.mark.parametrize(
    "scenario, tmin, expect",
    [
        ("paper-3", 29.0, "never fell below 29.00 N"),  # the law's own thrust pushed it down
        ("paper-3", 0.0, "f >= 0"),  # clipped at the rotor floor
        ("paper-3-ideal", 29.0, "never fell below 29.00 N"),
    ],
)
def test_flip_reason_follows_the_logged_thrust(scenario, tmin, expect):
    sc = load_scenario(scenario)
    m = dict(
        diverged=False,
        diverge_t_s=None,
        att_err_settle_0p01_s=3.5,
        att_err_final_rad=0.001,
        pos_settle_s=6.0,
        track_err_final_m=0.004,
        pos_err_peak_m=2.6,
        thrust_min_n=tmin,
        thrust_max_n=120.0,
        z_below_max_m=2.5,
    )
    claims = {c.id: c for c in evaluate_claims(sc, "paper", m)}
    over = claims["case3.overshoot_0p08"]
    assert over.holds is False and expect in over.reason and "2.50 m below x_d" in over.reason
    assert not claims["case3.pos_2s"].holds
    ok = dict(m, pos_err_peak_m=0.05, pos_settle_s=1.5, att_err_settle_0p01_s=1.0)
    assert all(c.holds for c in evaluate_claims(sc, "paper", ok))


def test_a_diverged_competitor_loses_the_comparison():
    good = dict(diverged=False, pos_settle_s=6.0, pos_err_peak_m=2.6)
    dead = dict(diverged=True, pos_settle_s=None, pos_err_peak_m=99.0)
    out = evaluate_comparisons({("paper-3", "paper"): good, ("paper-3", "lee"): dead})
    assert len(out) == 2 and all(c.holds and "diverged" in c.note for c in out)
    out = evaluate_comparisons({("paper-3", "paper"): dead, ("paper-3", "lee"): good})
    assert all(c.holds is False for c in out)


def _case1_metrics(**kw):
    m = dict(
        diverged=False,
        diverge_t_s=None,
        att_err_settle_0p05_s=0.9,
        att_err_settle_0p01_s=1.9,
        att_err_final_rad=1e-9,
        z_settle_s=0.0,
        z_err_final_m=0.0,
        speed_settle_s=1.5,
        mass_initial_kg=4.0,
        tether_tension_max_n=0.0,
    )
    m.update(kw)
    return m


def test_case1_on_the_tether_explains_its_bounded_lag_and_the_tether_force():
    sc = load_scenario("paper-1")
    kv = make_param_store()["PAP_KV"]
    v = R * W
    m = _case1_metrics(
        lag_final_s=0.66,
        path_err_final_m=1e-6,
        track_err_final_m=1.0,
        radius_final_m=R,
        speed_final_mps=v,
        tether_tension_max_n=4.0 * v * v / R,
    )
    claims = {c.id: c for c in evaluate_claims(sc, "paper", m)}
    assert all(c.holds for c in claims.values())
    lat = claims["case1.latency_1s"]
    assert f"1/k_v = {1 / kv:.3f} s" in lat.note  # the spin-up loss of a_d = k_v (v1 - v) from rest
    assert f"m u^2 / l_t = {4.0 * v * v / R:.2f} N" in lat.note  # the tether makes the centripetal force


def test_case1_free_explains_its_offset_lag_growth_and_attitude_error():
    sc = load_scenario("paper-1-free")
    p = make_param_store()
    u, e = 1.62, 0.37
    rho = R + e
    rate = u / rho
    tilt = math.atan(u * rate / 9.81)
    m = _case1_metrics(
        att_err_settle_0p01_s=2.4,
        att_err_final_rad=tilt * rate / p["PAP_KR"],
        lag_final_s=2.3,
        path_err_final_m=e,
        track_err_final_m=3.4,
        radius_final_m=rho,
        speed_final_mps=u,
    )
    claims = {c.id: c for c in evaluate_claims(sc, "paper", m)}
    lat = claims["case1.latency_1s"]
    assert lat.holds is False
    assert f"by a further {1 - rate / W:.3f} s every second" in lat.reason  # turns at u / (r + e) < w
    offset = -R / 2 + math.sqrt(R * R / 4 + u * u / (p["PAP_KV"] * p["PAP_KP"]))  # e (r + e) = u^2 / (k_v k_p)
    assert f"{offset:.3f} m outside predicted" in lat.note
    att = claims["case1.att_zero_2s"]
    assert att.holds is False and f"tilt * rate / k_R = {tilt * rate / p['PAP_KR']:.4f} rad" in att.reason
    assert claims["case1.att_0p05_1s"].holds and claims["case1.speed_3s"].holds
    # the run's own gains are the ones explained: a stiffer eq. (9) gain predicts a smaller offset
    stiff = {c.id: c for c in evaluate_claims(sc, "paper", m, {"params": {"PAP_KP": 4.0}})}
    offset4 = -R / 2 + math.sqrt(R * R / 4 + u * u / (p["PAP_KV"] * 4.0))
    assert f"{offset4:.3f} m outside predicted" in stiff["case1.latency_1s"].note
