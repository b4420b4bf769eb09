"""The acceleration feed-forward of ``paper-adaptive`` (issue 15, docs/feedforward.md), judged by physics.

Eq. (20) ``a_d = k_v (v1 - v)`` has no acceleration feed-forward, so on an untethered circle the
centripetal acceleration V^2 / (r + e) must come from a standing velocity error k_p e: the vehicle
flies a concentric circle whose radial offset e solves ``e (r + e) = V^2 / (k_v k_p)``. The
feed-forward (the derivative of eq. (9)'s v1 along the flight) removes it; switched off, it is back.
Runs: the in-process runner (rotors, 1 kHz plant, 250 Hz control), assumed mass 4 kg.
"""

import dataclasses
import math

import numpy as np
import pytest

from autopilot.laws.controllers.paper_adaptive import FF_FULL, FF_OFF, FF_PATH, v1_rate
from autopilot.laws.differential_trajectory import DifferentialTrajectory
from autopilot.laws.trajectory import Trajectory
from gcs_tools.claims import evaluate_claims, evaluate_comparisons
from gcs_tools.metrics import compute_metrics, final_mask
from gcs_tools.runners.inprocess import run_scenario
from simulator.scenario import load_scenario

K_V = 1.5  # eq. (28), PAP_KV
K_P = 2.0  # PAP_KP default
R = 2.0


def circle_scenario(tmp_path, name, omega, extra_environment="", events="[]", duration_s=15.0):
    """An untethered circle r = 2 m about the origin starting on it at rest (paper-1's layout)."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        f"name: {name}\n"
        f"duration_s: {duration_s}\n"
        "initial: {position_ned: [2.0, 0.0, 0.0]}\n"
        f"trajectory: {{type: circle, radius_m: {R}, omega_rad_s: {omega!r}, center_ned: [0, 0, 0]}}\n"
        f"environment: {{ground: false{extra_environment}}}\n"
        "actuator: motors\n"
        f"events: {events}\n"
    )
    return load_scenario(path)


def predicted_offset_m(speed_m_s, k_p=K_P, r=R):
    """Root e > 0 of e (r + e) = V^2 / (k_v k_p): centripetal V^2/(r+e) made by k_v k_p e."""
    return -r / 2.0 + math.sqrt(r * r / 4.0 + speed_m_s**2 / (K_V * k_p))


def radial(log):
    """(mean radial offset rho - r [m], mean horizontal speed [m/s]) over the last 20 %."""
    fin = final_mask(log.t_s)
    x = log.position_ned_m[fin]
    v = log.velocity_ned_m_s[fin]
    return float(np.mean(np.hypot(x[:, 0], x[:, 1]) - R)), float(np.mean(np.hypot(v[:, 0], v[:, 1])))


@pytest.mark.parametrize("k_p", [2.0, 3.0])
def test_paper_law_flies_the_offset_circle_of_the_formula(tmp_path, k_p):
    """paper on r = 2 m at 2 m/s: the radial offset is the formula's, with the flown speed (the
    centripetal balance itself) within 3 %, with the scheduled r w within 10 % (the vehicle flies
    a few % faster than r w: the paper's attitude loop lags the rotating thrust vector)."""
    sc = circle_scenario(tmp_path, "clean-circle", 1.0)
    e, speed = radial(run_scenario(sc, "paper", params={"PAP_KP": k_p}))
    assert e == pytest.approx(predicted_offset_m(speed, k_p), rel=0.03)
    assert e == pytest.approx(predicted_offset_m(R * 1.0, k_p), rel=0.10)
    assert speed == pytest.approx(R * 1.0, rel=0.10)


def test_feedforward_removes_the_offset_and_off_brings_it_back(tmp_path):
    """Today's paper-1 (eq. (29), untethered; issue 13 names it paper-1-free): with the
    feed-forward the path error is below 2 cm, a twentieth of the formula's offset; with
    ADA_FF = 0 (and the angular-rate feed-forward off, ADA_WFF_W = 0) the offset of the formula is
    back, the same as the paper law's."""
    sc = circle_scenario(tmp_path, "paper-1-free-copy", math.pi / 4)
    e_pred = predicted_offset_m(R * math.pi / 4)  # 0.35 m
    on = run_scenario(sc, "paper-adaptive")
    m_on = compute_metrics(on, sc)
    assert not m_on["diverged"]
    assert m_on["path_err_final_m"] < 0.02
    assert abs(radial(on)[0]) < e_pred / 20.0
    off = run_scenario(sc, "paper-adaptive", params={"ADA_FF": 0, "ADA_WFF_W": 0})
    e_off, speed_off = radial(off)
    assert e_off == pytest.approx(predicted_offset_m(speed_off), rel=0.03)
    assert e_off == pytest.approx(radial(run_scenario(sc, "paper"))[0], abs=1e-3)


def test_wind_drag_and_mass_change_circle():
    """circle-wind-mass: 2 m/s on r = 2 m, eq. (31) drag, 2 m/s wind, 4 -> 6 kg at 5 s. paper-adaptive
    meets the issue's targets (path and z error < 5 cm at the end, z peak < 0.1 m after the
    change, tilt within the vehicle's limit) and beats paper, Lee and PID; without feed-forward
    the radial offset (~0.5 m) is back. The wind needs no horizontal integral."""
    sc = load_scenario("circle-wind-mass")
    metrics = {}
    for name in ("paper-adaptive", "paper", "lee", "pid"):
        metrics[(sc.name, name)] = compute_metrics(run_scenario(sc, name), sc)
    ada = metrics[(sc.name, "paper-adaptive")]
    claims = evaluate_claims(sc, "paper-adaptive", ada)
    assert len(claims) == 4 and all(c.holds for c in claims), [c.reason for c in claims if not c.holds]
    paper = {c.id: c.holds for c in evaluate_claims(sc, "paper", metrics[(sc.name, "paper")])}
    assert not paper["circle-wind-mass.path_0p05"] and not paper["circle-wind-mass.z_0p05"]
    cmp = evaluate_comparisons(metrics)
    assert len(cmp) == 6 and all(c.holds for c in cmp), [c.reason for c in cmp if not c.holds]
    off = compute_metrics(run_scenario(sc, "paper-adaptive", params={"ADA_FF": 0}), sc)
    assert off["path_err_final_m"] > 0.7 * predicted_offset_m(R * 1.0)


@pytest.mark.parametrize("name", ["paper-2a", "paper-3"])
def test_paper_scenarios_without_a_flyable_feedforward_are_unchanged(name):
    """Case 3 holds a point (x_d'' = 0) and case 2a asks for 55 m/s^2, more than the rotors give
    (the tether carries it; ADA_FF_AMAX gates it): the first seconds fly exactly as with ADA_FF = 0."""
    sc = dataclasses.replace(load_scenario(name), duration_s=3.0)
    on = run_scenario(sc, "paper-adaptive")
    off = run_scenario(sc, "paper-adaptive", params={"ADA_FF": 0})
    np.testing.assert_array_equal(on.position_ned_m, off.position_ned_m)
    np.testing.assert_array_equal(on.q_wxyz, off.q_wxyz)


# --- the kernel -------------------------------------------------------------------------------


def ff(trajectory, x, v, mode=FF_PATH, k_p=K_P, limit=math.inf, a_max=0.0):
    """(a_ff, t1') of :func:`v1_rate` at the eq. (9) reference of x on ``trajectory``."""
    ref = DifferentialTrajectory(k_p, limit, search_window_s=0.5).update(np.asarray(x, float), trajectory)
    t, pos, vel, acc, jerk, yaw, n = trajectory.buffers()
    out = np.empty(3)
    tdot = v1_rate(
        t, pos, vel, acc, jerk, yaw, n, ref.t1_s, ref.at_end, np.asarray(x, float), np.asarray(v, float),
        k_p, limit, mode, a_max, np.empty(14), out,
    )  # fmt: skip
    return out, tdot


@pytest.mark.parametrize("rho", [1.5, 2.0, 2.5])
def test_path_term_on_a_circle(rho):
    """At radius rho moving tangentially at V_t, the nearest point turns at V_t / rho, so t1' =
    V_t / (rho w) and a_ff = x_d''(t1) t1' points to the centre with r w V_t / rho; a radial
    velocity does not move the nearest point."""
    w, vt = 1.0, 1.7
    traj = Trajectory.circle(R, w, duration_s=20.0)
    phi = 1.0
    u_r = np.array([math.cos(phi), math.sin(phi), 0.0])
    u_t = np.array([-math.sin(phi), math.cos(phi), 0.0])
    a, tdot = ff(traj, rho * u_r, vt * u_t + 0.8 * u_r)
    assert tdot == pytest.approx(vt / (rho * w), rel=1e-3)
    np.testing.assert_allclose(a, -R * w * vt / rho * u_r, atol=2e-3 * R * w * vt / rho)


def test_full_derivative_matches_a_finite_difference_of_eq9():
    """FF_FULL is dv1/dt along a motion x(t) = x0 + v t: the central difference of eq. (9)'s v1
    (as the controller computes it), off the path, with and without the correction saturated.
    With h = 50 ms t1 spans ~50 samples of the path, which averages the sub-sample sawtooth of t1 on the
    sampled polyline (the search projects on chords), and keeps the O(h^2) error small."""
    traj = Trajectory.circle(R, 1.3, duration_s=20.0)
    x0 = np.array([1.1, 2.0, -0.3])
    v = np.array([-1.2, 0.7, 0.4])
    h = 0.05
    for limit in (math.inf, 0.8):
        v1 = [DifferentialTrajectory(K_P, limit).update(x0 + s * h * v, traj, t_hint_s=1.0).v1_ned_m_s for s in (-1, 1)]
        fd = (v1[1] - v1[0]) / (2 * h)
        a, _ = ff(traj, x0, v, mode=FF_FULL, limit=limit)
        np.testing.assert_allclose(a, fd, atol=0.01 * np.linalg.norm(fd))


def test_hold_point_end_of_path_and_gate():
    """No path term at a hold point or past the end; the full derivative there is -k_p v. The gate
    ADA_FF_AMAX scales the feed-forward by clip(2 - |x_d''| / a_max, 0, 1)."""
    v = np.array([0.3, -0.2, 1.0])
    hold = Trajectory.hold((0.0, 0.0, 0.0))
    np.testing.assert_array_equal(ff(hold, (0.5, 0, 0), v)[0], 0.0)
    np.testing.assert_allclose(ff(hold, (0.5, 0, 0), v, mode=FF_FULL)[0], -K_P * v, rtol=1e-12)
    short = Trajectory.circle(R, 1.0, duration_s=1.0)  # ends at phase 1 rad
    end = 2.0 * np.array([math.cos(1.2), math.sin(1.2), 0.0])
    np.testing.assert_array_equal(ff(short, end, v)[0], 0.0)
    fast = Trajectory.circle(R, 5.25, duration_s=3.0)  # case 2a: |x_d''| = 55.1 m/s^2
    x, vt = np.array([R, 0.0, 0.0]), np.array([0.0, 10.5, 0.0])
    full, _ = ff(fast, x, vt)
    assert np.linalg.norm(full) == pytest.approx(55.1, rel=0.01)
    np.testing.assert_array_equal(ff(fast, x, vt, a_max=10.0)[0], 0.0)
    np.testing.assert_allclose(ff(fast, x, vt, a_max=55.125 / 1.5)[0], 0.5 * full, rtol=1e-9)
    np.testing.assert_array_equal(ff(fast, x, vt, mode=FF_OFF)[0], 0.0)


def test_kernel_matches_python_source():
    rng = np.random.default_rng(3)
    traj = Trajectory.circle(R, 1.3, duration_s=10.0)
    t, pos, vel, acc, jerk, yaw, n = traj.buffers()
    for _ in range(20):
        args = (
            t, pos, vel, acc, jerk, yaw, n, rng.uniform(0, 10), bool(rng.integers(2)), rng.normal(0, 2, 3),
            rng.normal(0, 2, 3), 2.0, rng.choice([math.inf, 0.5]), int(rng.integers(3)), rng.choice([0.0, 3.0]),
        )  # fmt: skip
        o1, o2 = np.empty(3), np.empty(3)
        r1 = v1_rate(*args, np.empty(14), o1)
        r2 = v1_rate.py_func(*args, np.empty(14), o2)
        assert r1 == pytest.approx(r2, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(o1, o2, rtol=1e-12, atol=1e-12)
