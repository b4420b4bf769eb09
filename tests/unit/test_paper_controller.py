"""The paper's controller (Section 3): the law's pieces, its diagnostics, and closed loops on the
simulated plant (`simulator.physics.plant.Plant`)."""

import math

import numpy as np
import pytest
from helpers import closed_loop

from autopilot.laws.controllers.paper import PARAMS, PaperController, paper_law
from autopilot.laws.controllers.registry import make_controller
from autopilot.laws.flight_stack import build_flight_stack
from autopilot.laws.model import VehicleModel
from autopilot.laws.so3 import exp_so3, rotation_angle
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind, VehicleState
from simulator.physics.plant import Plant
from sitl_common.params import ParamError
from sitl_common.rotation import quat_to_rotation
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
J = np.array(VEHICLE.inertia_kg_m2, dtype=float)
G = VEHICLE.gravity_m_s2
DT = 0.004  # 250 Hz control
MODEL = VehicleModel(4.0, J, G)


def _state(x=(0, 0, 0), v=(0, 0, 0), q=(1, 0, 0, 0), w=(0, 0, 0), t=0.0):
    return VehicleState(t, np.array(x, float), np.array(v, float), np.array(q, float), np.array(w, float))


def fly(
    params,
    trajectory,
    duration_s,
    x0=(0, 0, 0),
    q0=(1, 0, 0, 0),
    tether=False,
    output_kind=OutputKind.MOTORS,
    controller_name=None,
    mass_event=None,
):
    """Plant at 1 kHz, flight stack at 250 Hz; returns (t, position, att_err, stack) arrays."""
    plant = Plant(VEHICLE, 1000.0)
    if tether:
        plant.set_tether("constraint", 2.0)
    plant.set_actuator("motors" if output_kind is OutputKind.MOTORS else "ideal-wrench")
    plant.reset(x0, q_wxyz=q0)
    stack = build_flight_stack(VEHICLE, params, controller_name, output_kind, DT)
    return (*closed_loop(plant, stack, trajectory, duration_s, DT, mass_event), stack)


# --------------------------------------------------------------------------- open-loop properties
def test_hover_command_is_weight_of_the_assumed_mass_and_level():
    for mass in (4.0, 5.5):
        c = PaperController(VehicleModel(mass, J, G), {}, DT)
        out = c.update(_state(), Trajectory.hold((0, 0, 0)))
        assert out.thrust_n == pytest.approx(mass * G, rel=1e-12)
        np.testing.assert_allclose(out.torque_frd_nm, 0.0, atol=1e-12)
        np.testing.assert_allclose(out.R_desired, np.eye(3), atol=1e-12)
        assert out.att_err_rad == pytest.approx(0.0, abs=1e-12)


def test_yaw_of_the_trajectory_sets_the_heading():
    c = PaperController(MODEL, {}, DT)
    out = c.update(_state(), Trajectory.hold((0, 0, 0), yaw_rad=0.5))
    np.testing.assert_allclose(out.R_desired, exp_so3(np.array([0, 0, 0.5])), atol=1e-12)
    assert out.att_err_rad == pytest.approx(0.5, abs=1e-9)
    assert out.torque_frd_nm[2] > 0  # turn clockwise seen from above (+z FRD) towards +0.5 rad


def test_diagnostics_follow_eq_9():
    traj = Trajectory.circle(2.0, 5.25, duration_s=5.0)
    x = np.array([2.3, 0.4, 0.1])
    c = PaperController(MODEL, {"PAP_KP": 3.0}, DT)
    out = c.update(_state(x=x, v=(0, 5, 0)), traj)
    ref = traj.sample(out.t1_s)
    np.testing.assert_allclose(out.x_ref_ned_m, ref.position_ned_m, atol=1e-12)
    np.testing.assert_allclose(out.v_desired_ned_m_s, 3.0 * (ref.position_ned_m - x) + ref.velocity_ned_m_s, atol=1e-9)
    # x_d(t1) is the nearest point of the circle: along the radius through x, in the plane z = 0
    r_xy = x[:2] / np.linalg.norm(x[:2]) * 2.0
    np.testing.assert_allclose(out.x_ref_ned_m, [r_xy[0], r_xy[1], 0.0], atol=1e-3)  # polyline search
    R = quat_to_rotation(np.array([1.0, 0, 0, 0]))
    assert out.att_err_rad == pytest.approx(rotation_angle(R.T @ out.R_desired), abs=1e-12)


def test_paper_literal_gain_and_correction_limit():
    traj = Trajectory.hold((0, 0, 0))
    x = np.array([0.3, 0.0, -0.4])
    lit = PaperController(MODEL, {"PAP_KP_LIT": 1}, DT).update(_state(x=x), traj)
    np.testing.assert_allclose(lit.v_desired_ned_m_s, -x / DT, rtol=1e-12)
    lim = PaperController(MODEL, {"PAP_KP_LIT": 1, "PAP_VCOR_MAX": 2.0}, DT).update(_state(x=x), traj)
    np.testing.assert_allclose(lim.v_desired_ned_m_s, -x / np.linalg.norm(x) * 2.0, rtol=1e-12)


def test_thrust_projection_option():
    traj = Trajectory.hold((0, 0, 0))
    for angle in (0.3, 1.0, 2.5, math.pi - 0.01):
        q = (math.cos(angle / 2), math.sin(angle / 2), 0, 0)  # rolled by `angle`
        paper = PaperController(MODEL, {}, DT).update(_state(q=q), traj)
        proj = PaperController(MODEL, {"CTRL_THR_PROJ": 1}, DT).update(_state(q=q), traj)
        assert paper.thrust_n == pytest.approx(4.0 * G)  # the paper keeps f = f_d whatever the attitude
        assert proj.thrust_n == pytest.approx(max(0.0, 4.0 * G * math.cos(angle)), abs=1e-9)
        np.testing.assert_allclose(proj.torque_frd_nm, paper.torque_frd_nm)


def test_bad_parameters_are_rejected_by_name():
    with pytest.raises(ParamError, match="PAP_KR"):
        PaperController(MODEL, {"PAP_KR": -1.0}, DT)
    with pytest.raises(ParamError, match="PAP_KP_LIT"):
        PaperController(MODEL, {"PAP_KP_LIT": 2}, DT)
    with pytest.raises(ValueError, match="CTRL_THR_PROJ"):
        PaperController(MODEL, {"CTRL_THR_PROJ": 3}, DT)
    with pytest.raises(ValueError, match="dt_s"):
        PaperController(MODEL, {}, 0.0)


def test_params_are_fully_declared():
    names = {s.name for s in PARAMS}
    assert {"PAP_KR", "PAP_KW", "PAP_KV", "PAP_KP", "PAP_KP_LIT", "PAP_VCOR_MAX"} <= names
    defaults = {s.name: s.default for s in PARAMS}
    assert (defaults["PAP_KR"], defaults["PAP_KW"], defaults["PAP_KV"]) == (11.0, 4.8, 1.5)  # eq. (28)
    assert defaults["PAP_KP_LIT"] == 0 and 0 < defaults["PAP_KP"] < 10
    for s in PARAMS:
        assert s.description and s.min <= s.default <= s.max and isinstance(s.unit, str)


def test_configure_keeps_the_search_point():
    traj = Trajectory.circle(2.0, 5.25, duration_s=10.0)
    c = PaperController(MODEL, {}, DT)
    c.update(_state(x=(2, 0, 0)), traj)
    for k in range(1, 400):  # fly the reference point around two loops
        ang = 5.25 * k * DT * 1.5
        c.update(_state(x=(2 * math.cos(ang), 2 * math.sin(ang), 0)), traj)
    t1 = c.update(_state(x=(2 * math.cos(ang), 2 * math.sin(ang), 0)), traj).t1_s
    assert t1 > 2 * math.pi / 5.25  # past the first loop
    c.configure({"PAP_KP": 3.0})
    assert c.update(_state(x=(2 * math.cos(ang), 2 * math.sin(ang), 0)), traj).t1_s == pytest.approx(t1)
    c.reset()
    assert c.update(_state(x=(2 * math.cos(ang), 2 * math.sin(ang), 0)), traj).t1_s < 2 * math.pi / 5.25


@pytest.mark.parametrize("name", ["paper", "paper-adaptive"])
def test_first_reference_is_on_the_lap_flown_now(name):
    """An upload of paper-1's circle (r = 2 m, w = pi/4) that starts 9 ms after now = 0 (uploads
    lie > 2 periods ahead): at x_d(0) = (2, 0, 0), t1 is the first sample, not x_d(0) one lap
    (8 s) later; and a flight that starts at t = 13 s picks that lap's point."""
    w = math.pi / 4
    t = np.round(np.arange(0.009, 24.0, 1e-3), 9)
    traj = Trajectory.from_arrays(t, np.stack([2 * np.cos(w * t), 2 * np.sin(w * t), 0 * t], axis=1))
    c = make_controller(name, MODEL, {}, DT)
    assert c.update(_state(x=(2, 0, 0), t=0.0), traj).t1_s == pytest.approx(0.009, abs=1e-9)
    c.reset()
    x13 = traj.sample(13.0).position_ned_m
    assert c.update(_state(x=x13, t=13.0), traj).t1_s == pytest.approx(13.0, abs=1e-6)


def test_kernels_match_their_python_source():
    rng = np.random.default_rng(7)
    for _ in range(20):
        args = (
            rng.normal(0, 3, 3),
            rng.normal(0, 3, 3),
            exp_so3(rng.normal(0, 2, 3)),
            rng.normal(0, 2, 3),
            rng.uniform(-3, 3),
            4.0,
            G,
            J,
            1.5,
            11.0,
            4.8,
            rng.normal(0, 1, 3),
            bool(rng.integers(2)),
        )
        for a, b in zip(paper_law(*args), paper_law.py_func(*args)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_registry_gives_the_paper_controller():
    c = make_controller("paper", MODEL, {}, DT)
    assert type(c) is PaperController and c.name == "paper"


# --------------------------------------------------------------------------- closed loop
def test_hover_holds_and_recovers_an_offset():
    """Level at rest on the setpoint: the rotors balance the weight and nothing moves. From a
    0.5 m offset the loop s^2 + k_v s + k_v k_p (k_v = 1.5, k_p = 2: decay 0.75 1/s) is back
    within 5 cm after 6 s."""
    hold = Trajectory.hold((0.0, 0.0, 0.0))
    _, x, att, _ = fly({}, hold, 2.0)
    assert np.abs(x).max() < 1e-6 and att.max() < 1e-6
    t, x, _, _ = fly({}, hold, 7.0, x0=(0.5, -0.3, 0.5))
    assert np.linalg.norm(x[t >= 6.0], axis=1).max() < 0.05


def test_attitude_converges_from_178_degrees_with_the_ideal_wrench():
    """Paper case 3's flip (178 deg about x) at a hover setpoint, idealised actuator."""
    q0 = (math.cos(math.radians(89.0)), math.sin(math.radians(89.0)), 0.0, 0.0)
    t, x, att, _ = fly({}, Trajectory.hold((0, 0, 0)), 4.0, q0=q0, output_kind=OutputKind.IDEAL_WRENCH)
    assert att[0] > math.radians(170)
    assert att[t >= 3.0].max() < 0.05


def test_high_speed_tethered_circle_is_held_with_the_default_gain():
    """Paper case 2a (r = 2 m, w = 5.25 rad/s, tether 2 m), rotors: after the start-up the
    vehicle stays on the path; the paper-literal 1/dt gain (250 1/s here) does not."""
    circle = Trajectory.circle(2.0, 5.25, duration_s=10.0)
    t, x, att, stack = fly({}, circle, 6.0, x0=(2, 0, 0), tether=True)
    late = t >= 4.5  # the start from rest (v0 = 0 against 10.5 m/s) leaves a ~0.4 m z transient
    r = np.hypot(x[late, 0], x[late, 1])
    assert np.abs(r - 2.0).max() < 0.05 and np.abs(x[late, 2]).max() < 0.05
    assert att[late].max() < 0.5
    _, x_lit, att_lit, _ = fly({"PAP_KP_LIT": 1}, circle, 5.0, x0=(2, 0, 0), tether=True)
    assert att_lit.max() > 2.0 or np.abs(x_lit[:, 2]).max() > 0.5
