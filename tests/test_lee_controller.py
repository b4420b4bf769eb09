"""Lee, Leok & McClamroch 2010 geometric controller: kernels, derivative, closed-loop physics."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from autopilot.allocation import Allocator
from autopilot.controllers.base import VehicleModel, make_controller
from autopilot.controllers.lee import (
    PARAMS,
    LeeController,
    all_finite,
    desired_rotation,
    lee_command,
    lee_moment,
    lee_step,
)
from autopilot.params import ParamError
from autopilot.so3 import exp_so3, rotation_angle
from autopilot.trajectory import Trajectory
from autopilot.types import VehicleState
from simulator.physics.plant import Plant
from simulator.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
MODEL = VehicleModel(VEHICLE.mass_kg, VEHICLE.inertia_kg_m2, VEHICLE.gravity_m_s2)
DT = 0.01  # 100 Hz control: the slowest rate the stack runs, the hardest for the loops
PHYS_PER_CTRL = 10  # 1 kHz physics
ALLOCATOR = Allocator(VEHICLE.airframe, VEHICLE.motor.max_speed_rad_s, VEHICLE.motor.min_speed_rad_s)
HOVER_SPEED = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)
# Eq. (32) / Lee 2010's flip: 178 deg about x (the printed matrix rounded to 4 digits).
R_FLIP = exp_so3(np.array([math.radians(178.0), 0.0, 0.0]))


def state_of(plant_state) -> VehicleState:
    s = plant_state
    return VehicleState(s.t_s, s.position_ned_m.copy(), s.velocity_ned_m_s.copy(), s.q_wxyz.copy(),
                        s.omega_frd_rad_s.copy())


def fly(controller, trajectory, duration_s, position_ned_m, q_wxyz=(1.0, 0.0, 0.0, 0.0), actuator="ideal-wrench"):
    """Closed loop on the plant (ideal wrench, or rotors through eq. (8) allocation); returns
    t, |x - x_d(t)|, attitude error per control period."""
    plant = Plant(VEHICLE, rate_hz=PHYS_PER_CTRL / DT)
    plant.set_actuator(actuator)
    plant.reset(position_ned_m, q_wxyz=q_wxyz, motor_speeds_rad_s=[HOVER_SPEED] * VEHICLE.airframe.n_motors)
    controller.reset()
    n = int(round(duration_s / DT))
    t, pos_err, att_err = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        state = state_of(plant.state)
        out = controller.update(state, trajectory)
        t[k] = state.t_s
        pos_err[k] = np.linalg.norm(state.position_ned_m - trajectory.sample(state.t_s).position_ned_m)
        att_err[k] = out.att_err_rad
        if actuator == "motors":
            plant.command_motors(ALLOCATOR.allocate(out.thrust_n, out.torque_frd_nm))
        else:
            plant.command_wrench(out.thrust_n, out.torque_frd_nm)
        plant.step(PHYS_PER_CTRL)
    return t, pos_err, att_err


def hover_state(t_s=0.0, x=(0.0, 0.0, -1.0)):
    return VehicleState(t_s, np.array(x, float), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))


# ------------------------------------------------------------------------------------ kernels
def test_kernels_match_their_python_source():
    rng = np.random.default_rng(3)
    J = np.ascontiguousarray(MODEL.inertia_kg_m2)
    for _ in range(5):
        x, v, xd, vd, ad, jd, w = (rng.normal(size=3) for _ in range(7))
        R = exp_so3(rng.normal(size=3))
        yaw, yaw_rate = rng.uniform(-3, 3), rng.normal()
        args = (x, v, R, xd, vd, ad, jd, yaw, yaw_rate, 64.0, 22.4, 4.0, 9.81)
        for a, b in zip(lee_command(*args), lee_command.py_func(*args)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        f, Rc, Wc = lee_command(*args)
        b3 = Rc[:, 2].copy()
        for a, b in zip(desired_rotation(b3, w, yaw, yaw_rate, R), desired_rotation.py_func(b3, w, yaw, yaw_rate, R)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        margs = (R, w, Rc, Wc, rng.normal(size=3), 8.81, 2.54, J)
        for a, b in zip(lee_moment(*margs), lee_moment.py_func(*margs)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        gains = np.array([64.0, 22.4, 8.81, 2.54, 0.02])
        mem_a = np.zeros(10)
        mem_b = np.zeros(10)
        for k in range(3):  # fresh step, then two differencing steps
            sargs = (0.01 * k, x + 0.01 * k, v, R, w, xd, vd, ad, jd, yaw + 0.01 * k, gains, 4.0, 9.81, J, 0.01)
            for a, b in zip(lee_step(*sargs, mem_a), lee_step.py_func(*sargs, mem_b)):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(mem_a, mem_b, rtol=1e-12, atol=1e-12)
    bad = np.array([0.0, np.nan, 1.0])
    assert all_finite(np.ones(3)) and all_finite.py_func(np.ones(3))
    assert not all_finite(bad) and not all_finite.py_func(bad)


def test_omega_c_feed_forward_matches_finite_difference_of_R_c():
    """Omega_c = (R_c^T R_c')^vee with R_c' analytic, against a central difference of R_c(t).

    The state follows the exact closed loop of Lee's translational law with R = R_c (then the
    model-predicted acceleration is the true one): e_x'' = -(k_x e_x + k_v e_v) / m, on a fast
    circle with a turning heading, so b_3c, b_2c and the yaw-rate terms all contribute.
    """
    m, g = 4.0, 9.81
    k_x, k_v = 16.0 * m, 5.6 * m
    r, w, yaw0, yaw_rate = 2.0, 1.3, 0.2, 0.7
    a_cl = np.array([[0.0, 1.0], [-k_x / m, -k_v / m]])
    e0 = np.array([[0.6, -0.4, 0.3], [0.5, 1.0, -0.8]])  # rows: e_x(0), e_v(0)

    def command(t):
        c, s = math.cos(w * t), math.sin(w * t)
        xd = np.array([r * c, r * s, -1.0])
        vd = np.array([-r * w * s, r * w * c, 0.0])
        ad = np.array([-r * w * w * c, -r * w * w * s, 0.0])
        jd = np.array([r * w ** 3 * s, -r * w ** 3 * c, 0.0])
        e = expm(a_cl * t) @ e0
        x, v = xd + e[0], vd + e[1]
        yaw = yaw0 + yaw_rate * t
        _, Rc, _ = lee_command(x, v, np.eye(3), xd, vd, ad, jd, yaw, yaw_rate, k_x, k_v, m, g)
        _, Rc, Wc = lee_command(x, v, Rc, xd, vd, ad, jd, yaw, yaw_rate, k_x, k_v, m, g)  # R = R_c
        return Rc, Wc

    h = 1e-5
    for t in (0.0, 0.3, 1.0, 2.5):
        Rc, Wc = command(t)
        W = Rc.T @ (command(t + h)[0] - command(t - h)[0]) / (2.0 * h)
        fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert np.linalg.norm(Wc) > 0.05  # the check is not trivially 0 == 0
        np.testing.assert_allclose(Wc, fd, atol=1e-6)


def test_omega_c_dot_is_the_filtered_difference_of_omega_c():
    """With LEE_WDOT_TAU = 0 the Omega_c' used in Lee (16) is the backward difference of Omega_c
    across control periods (on a circle with fixed heading Omega_c changes, so it is non-zero)."""
    ctrl = LeeController(MODEL, {"LEE_WDOT_TAU": 0.0}, DT)  # no filter: plain backward difference
    traj = Trajectory.circle(2.0, math.pi / 4, duration_s=20.0)
    m, g = MODEL.mass_kg, MODEL.gravity_m_s2
    wc, gains = [], ctrl.gains
    for k in range(3):
        t = 1.0 + k * DT
        ref = traj.sample(t)
        # on the reference, level attitude replaced by R_c so the state is self-consistent
        _, Rc, _ = lee_command(ref.position_ned_m, ref.velocity_ned_m_s, np.eye(3), ref.position_ned_m,
                               ref.velocity_ned_m_s, ref.acceleration_ned_m_s2, ref.jerk_ned_m_s3, 0.0, 0.0,
                               gains["k_x"], gains["k_v"], m, g)
        _, _, Wc = lee_command(ref.position_ned_m, ref.velocity_ned_m_s, Rc, ref.position_ned_m,
                               ref.velocity_ned_m_s, ref.acceleration_ned_m_s2, ref.jerk_ned_m_s3, 0.0, 0.0,
                               gains["k_x"], gains["k_v"], m, g)
        wc.append(Wc)
        ctrl.update(VehicleState(t, ref.position_ned_m.copy(), ref.velocity_ned_m_s.copy(),
                                 np.array([1.0, 0, 0, 0]), np.zeros(3), R=Rc), traj)
    np.testing.assert_allclose(ctrl._mem[7:10], (wc[2] - wc[1]) / DT, atol=1e-9)
    assert np.linalg.norm(ctrl._mem[7:10]) > 1e-3


# ------------------------------------------------------------------------- closed-loop physics
@pytest.mark.parametrize("actuator", ["ideal-wrench", "motors"])
def test_hover_converges_from_one_metre_offset(actuator):
    """Lee's translational loop: omega_n = sqrt(LEE_KX) = 4 rad/s, zeta = LEE_KV / (2 omega_n) = 0.7,
    so the error decays like exp(-2.8 t) with ~5 % overshoot."""
    target = np.array([0.0, 0.0, -2.0])
    t, e, att = fly(LeeController(MODEL, {}, DT), Trajectory.hold(target), 5.0, target + [1.0, 0.0, 0.0],
                    actuator=actuator)
    assert e[0] == pytest.approx(1.0)
    assert e[t >= 3.0].max() < 1e-2
    assert e[-1] < 1e-3
    assert att[-1] < 1e-3
    # no more than twice the linear overshoot: the position error never grows back above 0.1 m
    first_cross = np.argmax(e < 0.1)
    assert e[first_cross:].max() < 0.1


def test_flip_recovery_paper_case_3():
    """R0 = 178 deg about x, hover at the origin, ideal-wrench actuator (negative thrust allowed)."""
    q0 = np.array([math.cos(math.radians(89.0)), math.sin(math.radians(89.0)), 0.0, 0.0])
    t, e, att = fly(LeeController(MODEL, {}, DT), Trajectory.hold((0.0, 0.0, 0.0)), 6.0, (0.0, 0.0, 0.0), q0)
    assert att[0] == pytest.approx(math.radians(178.0), abs=1e-6)
    assert att[t >= 4.0].max() < 0.05
    assert e[-1] < 0.05


@pytest.mark.parametrize("actuator", ["ideal-wrench", "motors"])
def test_tracks_low_speed_circle(actuator):
    """Paper case 1 trajectory (r = 2 m, w = pi/4 rad/s), starting at rest on the circle.

    With the exact model and the m x_d'' feed-forward the error decays to ~0; without it the
    steady error would be |x_d''| / LEE_KX = 1.23 / 16 = 0.077 m, so 0.01 m is the criterion."""
    traj = Trajectory.circle(2.0, math.pi / 4, duration_s=20.0)
    t, e, att = fly(LeeController(MODEL, {}, DT), traj, 12.0, (2.0, 0.0, 0.0), actuator=actuator)
    assert e[t >= 6.0].max() < 0.01
    assert att[t >= 6.0].max() < 0.01


# ------------------------------------------------------------------------ interface behaviour
def test_output_fields_are_the_time_indexed_reference():
    traj = Trajectory.circle(2.0, math.pi / 4, duration_s=20.0)
    ctrl = make_controller("lee", MODEL, {}, DT)
    assert isinstance(ctrl, LeeController)
    R = exp_so3(np.array([0.1, -0.2, 0.3]))
    state = VehicleState(1.5, np.array([2.0, 0.5, 0.1]), np.array([0.1, 0.2, 0.3]), np.array([1.0, 0, 0, 0]),
                         np.array([0.1, 0.0, -0.2]), R=R)
    out = ctrl.update(state, traj)
    ref = traj.sample(1.5)
    np.testing.assert_allclose(out.x_ref_ned_m, ref.position_ned_m)
    np.testing.assert_allclose(out.v_desired_ned_m_s, ref.velocity_ned_m_s)
    assert out.t1_s == 1.5
    assert out.att_err_rad == pytest.approx(rotation_angle(R.T @ out.R_desired), abs=1e-12)
    np.testing.assert_allclose(out.R_desired.T @ out.R_desired, np.eye(3), atol=1e-12)
    # f = -A . R e3 (Lee 15), with the absolute gains k = LEE_K* x m
    m, g = MODEL.mass_kg, MODEL.gravity_m_s2
    A = (-16.0 * m * (state.position_ned_m - ref.position_ned_m) - 5.6 * m * (state.velocity_ned_m_s - ref.velocity_ned_m_s)
         - m * g * np.array([0, 0, 1.0]) + m * ref.acceleration_ned_m_s2)
    assert out.thrust_n == pytest.approx(-A @ R[:, 2], rel=1e-12)
    np.testing.assert_allclose(out.R_desired[:, 2], -A / np.linalg.norm(A), atol=1e-12)


def test_hover_at_the_setpoint_asks_for_weight_and_no_torque():
    ctrl = LeeController(MODEL, {}, DT)
    out = ctrl.update(hover_state(), Trajectory.hold((0.0, 0.0, -1.0)))
    assert out.thrust_n == pytest.approx(MODEL.mass_kg * MODEL.gravity_m_s2)
    np.testing.assert_allclose(out.torque_frd_nm, 0.0, atol=1e-12)
    assert out.att_err_rad == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("field", ["position_ned_m", "velocity_ned_m_s", "omega_frd_rad_s", "q_wxyz", "t_s"])
def test_non_finite_state_raises_and_changes_nothing(field):
    ctrl = LeeController(MODEL, {}, DT)
    traj = Trajectory.hold((0.0, 0.0, -1.0))
    ctrl.update(hover_state(0.0, (0.1, 0.0, -1.0)), traj)
    mem = ctrl._mem.copy()
    good = hover_state(DT)
    values = {f: getattr(good, f) for f in ("t_s", "position_ned_m", "velocity_ned_m_s", "q_wxyz", "omega_frd_rad_s")}
    if field == "t_s":
        values["t_s"] = math.nan
    else:
        bad = np.array(values[field], float)
        bad[0] = math.nan
        values[field] = bad
    with pytest.raises(ValueError, match=field):
        ctrl.update(VehicleState(**values), traj)
    np.testing.assert_array_equal(ctrl._mem, mem)


def test_reset_forgets_the_differences():
    traj = Trajectory.circle(2.0, math.pi / 4, duration_s=20.0)
    states = [VehicleState(k * DT, np.array([2.0, 0.3 * k, 0.0]), np.array([0.0, 1.0, 0.0]),
                           np.array([1.0, 0, 0, 0]), np.zeros(3)) for k in range(4)]
    used = LeeController(MODEL, {}, DT)
    for s in states[:3]:
        used.update(s, traj)
    assert np.any(used._mem[7:10] != 0.0)  # Omega_c' has been estimated
    used.reset()
    assert np.all(used._mem == 0.0)
    fresh = LeeController(MODEL, {}, DT)
    a, b = used.update(states[3], traj), fresh.update(states[3], traj)
    np.testing.assert_array_equal(a.torque_frd_nm, b.torque_frd_nm)


def test_configure_rereads_gains_and_rejects_bad_values():
    ctrl = LeeController(MODEL, {}, DT)
    assert ctrl.gains["k_x"] == pytest.approx(16.0 * MODEL.mass_kg)
    ctrl.configure({"LEE_KX": 8.0, "LEE_KR": 4.0})
    assert ctrl.gains["k_x"] == pytest.approx(8.0 * MODEL.mass_kg)
    assert ctrl.gains["k_R"] == 4.0
    with pytest.raises(ParamError, match="LEE_KV"):
        ctrl.configure({"LEE_KX": 10.0, "LEE_KV": -1.0})
    assert ctrl.gains["k_x"] == pytest.approx(8.0 * MODEL.mass_kg)  # unchanged by the failed call
    assert {p.name for p in PARAMS} == {"LEE_KX", "LEE_KV", "LEE_KR", "LEE_KOMEGA", "LEE_WDOT_TAU"}
    assert all(p.name.startswith("LEE_") and p.unit is not None and p.description for p in PARAMS)
