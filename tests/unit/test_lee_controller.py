"""Lee, Leok & McClamroch 2010 geometric controller: kernels, derivative, closed-loop physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import DT, MODEL, fly
from scipy.linalg import expm

from autopilot.laws.controllers.lee import (
    PARAMS,
    LeeController,
    desired_rotation,
    lee_command,
    lee_moment,
    lee_step,
)
from autopilot.laws.controllers.registry import make_controller
from autopilot.laws.flight_stack import FlightStack
from autopilot.laws.so3 import exp_so3, rotation_angle
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from sitl_common.params import ParamError

# Eq. (32) / Lee 2010's flip: 178 deg about x (the printed matrix rounded to 4 digits).
R_FLIP = exp_so3(np.array([math.radians(178.0), 0.0, 0.0]))
Q_FLIP = np.array([math.cos(math.radians(89.0)), math.sin(math.radians(89.0)), 0.0, 0.0])
INF = math.inf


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
        for f_lo, f_hi in ((-INF, INF), (0.0, INF), (5.0, 50.0)):
            args = (x, v, R, xd, vd, ad, jd, yaw, yaw_rate, 64.0, 22.4, 4.0, 9.81, f_lo, f_hi)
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
            sargs = (
                0.01 * k,
                x + 0.01 * k,
                v,
                R,
                w,
                xd,
                vd,
                ad,
                jd,
                yaw + 0.01 * k,
                gains,
                4.0,
                9.81,
                J,
                0.01,
                0.0,
                50.0,
            )
            for a, b in zip(lee_step(*sargs, mem_a), lee_step.py_func(*sargs, mem_b)):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(mem_a, mem_b, rtol=1e-12, atol=1e-12)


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
        jd = np.array([r * w**3 * s, -r * w**3 * c, 0.0])
        e = expm(a_cl * t) @ e0
        x, v = xd + e[0], vd + e[1]
        yaw = yaw0 + yaw_rate * t
        _, Rc, _ = lee_command(x, v, np.eye(3), xd, vd, ad, jd, yaw, yaw_rate, k_x, k_v, m, g, -INF, INF)
        _, Rc, Wc = lee_command(x, v, Rc, xd, vd, ad, jd, yaw, yaw_rate, k_x, k_v, m, g, -INF, INF)  # R = R_c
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
        _, Rc, _ = lee_command(
            ref.position_ned_m,
            ref.velocity_ned_m_s,
            np.eye(3),
            ref.position_ned_m,
            ref.velocity_ned_m_s,
            ref.acceleration_ned_m_s2,
            ref.jerk_ned_m_s3,
            0.0,
            0.0,
            gains["k_x"],
            gains["k_v"],
            m,
            g,
            -INF,
            INF,
        )
        _, _, Wc = lee_command(
            ref.position_ned_m,
            ref.velocity_ned_m_s,
            Rc,
            ref.position_ned_m,
            ref.velocity_ned_m_s,
            ref.acceleration_ned_m_s2,
            ref.jerk_ned_m_s3,
            0.0,
            0.0,
            gains["k_x"],
            gains["k_v"],
            m,
            g,
            -INF,
            INF,
        )
        wc.append(Wc)
        ctrl.update(
            VehicleState(
                t, ref.position_ned_m.copy(), ref.velocity_ned_m_s.copy(), np.array([1.0, 0, 0, 0]), np.zeros(3), R=Rc
            ),
            traj,
        )
    np.testing.assert_allclose(ctrl._mem[7:10], (wc[2] - wc[1]) / DT, atol=1e-9)
    assert np.linalg.norm(ctrl._mem[7:10]) > 1e-3


# ------------------------------------------------------------------------- closed-loop physics
@pytest.mark.parametrize("actuator", ["ideal-wrench", "motors"])
def test_hover_converges_from_one_metre_offset(actuator):
    """Lee's translational loop: omega_n = sqrt(LEE_KX) = 4 rad/s, zeta = LEE_KV / (2 omega_n) = 0.7,
    so the error decays like exp(-2.8 t) with ~5 % overshoot."""
    target = np.array([0.0, 0.0, -2.0])
    t, e, att = fly(
        LeeController(MODEL, {}, DT), Trajectory.hold(target), 5.0, target + [1.0, 0.0, 0.0], actuator=actuator
    )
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


def test_omega_c_follows_the_thrust_the_actuator_realises():
    """Upside down Lee's f = -A . R e3 is negative; rotors realise f' = clip(f, f_lo, f_hi) instead.
    Omega_c must then be the derivative of R_c along the motion that thrust really produces:
    a = g e3 - f'/m R e3 (here f' = 0: free fall), checked against a central difference of R_c
    along x(t) = x0 + v0 t + a t^2 / 2 (R fixed). With f unclipped the prediction is wrong."""
    m, g, k_x, k_v = 4.0, 9.81, 64.0, 22.4
    R = R_FLIP
    x0, v0 = np.array([0.3, -0.2, 0.4]), np.array([0.5, 0.2, 1.0])
    xd, vd, ad, jd = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)
    f, Rc, Wc = lee_command(x0, v0, R, xd, vd, ad, jd, 0.0, 0.0, k_x, k_v, m, g, 0.0, INF)
    assert f < 0.0  # the law asks the rotors to pull the vehicle up while it is upside down
    a = np.array([0.0, 0.0, g])  # what the rotors do with a negative request: nothing (f' = 0)

    def rc_at(t):
        return lee_command(
            x0 + v0 * t + 0.5 * a * t * t, v0 + a * t, R, xd, vd, ad, jd, 0.0, 0.0, k_x, k_v, m, g, 0.0, INF
        )[1]

    h = 1e-6
    W = Rc.T @ (rc_at(h) - rc_at(-h)) / (2.0 * h)
    fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(Wc, fd, atol=1e-6)
    f2, Rc2, Wc_unclipped = lee_command(x0, v0, R, xd, vd, ad, jd, 0.0, 0.0, k_x, k_v, m, g, -INF, INF)
    assert f2 == f and np.array_equal(Rc2, Rc)  # the bounds change the prediction only
    assert np.linalg.norm(Wc_unclipped - fd) > 0.1


def test_thrust_prediction_bounds_learn_from_the_realised_wrench():
    ctrl = LeeController(MODEL, {}, DT)
    traj = Trajectory.hold((0.0, 0.0, 0.0))
    flipped = VehicleState(0.0, np.zeros(3), np.zeros(3), Q_FLIP, np.zeros(3))
    assert ctrl.thrust_prediction_bounds() == (0.0, INF)  # nothing observed: rotors cannot push
    f = ctrl.update(flipped, traj).thrust_n
    assert f < 0.0
    ctrl.observe_realised_wrench(2.0)  # the allocator raised it to what the torque needs
    assert ctrl.thrust_prediction_bounds() == (2.0, INF)
    ctrl.update(VehicleState(DT, np.zeros(3), np.zeros(3), Q_FLIP, np.zeros(3)), traj)
    ctrl.observe_realised_wrench(-1.0e-3)  # above the command, yet negative: this actuator can push
    assert ctrl.actuator_can_push
    assert ctrl.thrust_prediction_bounds() == (-1.0e-3, INF)
    ctrl.reset()  # forgets the last command, not what the actuator can do
    assert ctrl.thrust_prediction_bounds() == (-INF, INF)
    hover = ctrl.update(hover_state(), Trajectory.hold((0.0, 0.0, -1.0)))
    ctrl.observe_realised_wrench(hover.thrust_n)  # realised as commanded: nothing assumed
    assert ctrl.thrust_prediction_bounds() == (-INF, INF)
    ctrl.set_actuator_can_push(False)
    ctrl.update(hover_state(DT), Trajectory.hold((0.0, 0.0, -1.0)))
    ctrl.observe_realised_wrench(30.0)  # saturated below the command (~39 N)
    assert ctrl.thrust_prediction_bounds() == (0.0, 30.0)


def test_ideal_wrench_stack_is_lee_2010_exactly():
    """Through an ideal-wrench flight stack (realised = commanded, negative allowed) the commands
    are those of the published law (prediction unbounded) from the first period on: the stack
    tells the law that the actuator can push. A bare law that was not told assumes rotors
    (f' >= 0) in its first period, which differs upside down."""
    traj = Trajectory.hold((0.0, 0.0, 0.0))
    J = np.ascontiguousarray(MODEL.inertia_kg_m2)
    for through_stack in (True, False):
        ctrl = LeeController(MODEL, {"LEE_LIMITS": 0}, DT)  # the set-point limits off: Lee 2010
        stack = FlightStack(ctrl, None, "ideal-wrench") if through_stack else None
        gains = np.array(list(ctrl.gains.values()))
        mem_lee, mem_rotor = np.zeros(10), np.zeros(10)
        rng = np.random.default_rng(5)
        for k in range(4):
            R = R_FLIP @ exp_so3(0.05 * rng.normal(size=3))
            state = VehicleState(
                k * DT, 0.1 * rng.normal(size=3), rng.normal(size=3), np.array([1.0, 0, 0, 0]), rng.normal(size=3), R=R
            )
            if stack is not None:
                cmd = stack.update(state, traj)
                thrust_n, torque = cmd.thrust_n, cmd.torque_frd_nm
            else:
                out = ctrl.update(state, traj)
                thrust_n, torque = out.thrust_n, out.torque_frd_nm
                ctrl.observe_realised_wrench(thrust_n)  # an ideal actuator realises the command
            args = (
                k * DT,
                state.position_ned_m,
                state.velocity_ned_m_s,
                R,
                state.omega_frd_rad_s,
                np.zeros(3),
                np.zeros(3),
                np.zeros(3),
                np.zeros(3),
                0.0,
                gains,
                MODEL.mass_kg,
                MODEL.gravity_m_s2,
                J,
                DT,
            )
            f, M_lee, _, _ = lee_step(*args, -INF, INF, mem_lee)
            # the same law, except that its first period predicted with f' = max(f, 0)
            _, M_rotor_first, _, _ = lee_step(*args, 0.0 if k == 0 else -INF, INF, mem_rotor)
            assert f < 0.0 and thrust_n == f  # upside down: Lee asks for negative thrust
            np.testing.assert_array_equal(torque, M_lee if through_stack else M_rotor_first)
        assert ctrl.actuator_can_push  # told by the stack, or learnt from the negative realised thrust
    assert not np.array_equal(M_lee, M_rotor_first)  # the untold first period does matter


def test_flip_recovery_with_rotors():
    """Paper case 3 with rotors (thrust >= 0, eq. (7)) through the allocator.

    Lee's e_R = 1/2 (R_c^T R - R^T R_c)^vee is sin(angle) near the inverted equilibrium, which
    the law leaves at the linearised rate lambda: J lambda^2 + k_Omega lambda - k_R = 0,
    lambda = 3.15 1/s, so the error passes 90 deg after ~ln((pi/2) / sin 2 deg) / lambda = 1.2 s.
    Meanwhile the rotors cannot hold it up: it falls freely (~1.3 s: ~8 m, ~13 m/s), and with at
    most (4.1 - 1) g of braking it needs a few more metres; the peak is bounded well below the
    100 m at which the unfixed law (A' predicted from the unrealisable negative thrust) was lost.
    After the righting, the position loop (omega_n = 4 rad/s, zeta = 0.7) brings it back."""
    ctrl = LeeController(MODEL, {"LEE_LIMITS": 0}, DT)  # the published law (its set-point limits off)
    t, e, att = fly(ctrl, Trajectory.hold((0.0, 0.0, 0.0)), 6.0, (0.0, 0.0, 0.0), Q_FLIP, actuator="motors")
    assert att[0] == pytest.approx(math.radians(178.0), abs=1e-6)
    assert att[20] < att[0] - 0.01  # the first commands turn it towards upright, not away
    lam = (-2.54 + math.sqrt(2.54**2 + 4 * 0.082 * 8.81)) / (2 * 0.082)
    t_90 = math.log((math.pi / 2) / math.sin(math.radians(2.0))) / lam
    assert t[np.argmax(att < math.pi / 2)] < 1.5 * t_90
    assert att[t >= 5.0].max() < 0.1
    assert e.max() < 20.0
    assert e[-1] < 0.01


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
    ctrl = make_controller("lee", MODEL, {"LEE_LIMITS": 0}, DT)  # the published law (2 m off: limits would act)
    assert isinstance(ctrl, LeeController)
    R = exp_so3(np.array([0.1, -0.2, 0.3]))
    state = VehicleState(
        1.5,
        np.array([2.0, 0.5, 0.1]),
        np.array([0.1, 0.2, 0.3]),
        np.array([1.0, 0, 0, 0]),
        np.array([0.1, 0.0, -0.2]),
        R=R,
    )
    out = ctrl.update(state, traj)
    ref = traj.sample(1.5)
    np.testing.assert_allclose(out.x_ref_ned_m, ref.position_ned_m)
    np.testing.assert_allclose(out.v_desired_ned_m_s, ref.velocity_ned_m_s)
    assert out.t1_s == 1.5
    assert out.att_err_rad == pytest.approx(rotation_angle(R.T @ out.R_desired), abs=1e-12)
    np.testing.assert_allclose(out.R_desired.T @ out.R_desired, np.eye(3), atol=1e-12)
    # f = -A . R e3 (Lee 15), with the absolute gains k = LEE_K* x m
    m, g = MODEL.mass_kg, MODEL.gravity_m_s2
    A = (
        -16.0 * m * (state.position_ned_m - ref.position_ned_m)
        - 5.6 * m * (state.velocity_ned_m_s - ref.velocity_ned_m_s)
        - m * g * np.array([0, 0, 1.0])
        + m * ref.acceleration_ned_m_s2
    )
    assert out.thrust_n == pytest.approx(-A @ R[:, 2], rel=1e-12)
    np.testing.assert_allclose(out.R_desired[:, 2], -A / np.linalg.norm(A), atol=1e-12)


def test_hover_at_the_setpoint_asks_for_weight_and_no_torque():
    ctrl = LeeController(MODEL, {}, DT)
    out = ctrl.update(hover_state(), Trajectory.hold((0.0, 0.0, -1.0)))
    assert out.thrust_n == pytest.approx(MODEL.mass_kg * MODEL.gravity_m_s2)
    np.testing.assert_allclose(out.torque_frd_nm, 0.0, atol=1e-12)
    assert out.att_err_rad == pytest.approx(0.0, abs=1e-12)


def test_reset_forgets_the_differences():
    traj = Trajectory.circle(2.0, math.pi / 4, duration_s=20.0)
    states = [
        VehicleState(
            k * DT, np.array([2.0, 0.3 * k, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([1.0, 0, 0, 0]), np.zeros(3)
        )
        for k in range(4)
    ]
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
    assert {p.name for p in PARAMS} == {"LEE_KX", "LEE_KV", "LEE_KR", "LEE_KOMEGA", "LEE_WDOT_TAU", "LEE_LIMITS",
                                        "LEE_TILT_MAX", "LEE_XY_VEL_MAX", "LEE_Z_VEL_MAX", "LEE_ACC_HOR_MAX",
                                        "LEE_ACC_UP_MAX", "LEE_ACC_DN_MAX"}  # fmt: skip
    assert all(p.name.startswith("LEE_") and p.unit is not None and p.description for p in PARAMS)


def test_flip_recovery_with_rotors_within_the_set_point_limits():
    """The same flip with the limits on (the default): the law still rights the vehicle and brings
    it back, more slowly: the climb back is held to LEE_Z_VEL_MAX and the acceleration limits, and
    it switches between the limited command (no feed-forward) and Lee's (measured with the
    defaults: upright (< 0.1 rad) from 2.7 s, a 1.1 rad excursion at 5 s when the climb's limit
    lets go, peak position error 17.0 m against 14.4 m unlimited, settled by 8 s)."""
    ctrl = LeeController(MODEL, {}, DT)
    t, e, att = fly(ctrl, Trajectory.hold((0.0, 0.0, 0.0)), 10.0, (0.0, 0.0, 0.0), Q_FLIP, actuator="motors")
    assert att[np.argmax(t >= 3.0)] < 0.2  # righted
    assert np.max(e) < 20.0
    assert att[t >= 8.5].max() < 0.05 and e[t >= 9.5].max() < 1.0


def test_within_the_limits_the_law_is_lees_bit_for_bit_and_beyond_them_the_tilt_is_held():
    """The limits act only where they are reached: near the reference the limited law returns
    exactly Lee's command; 2 m off at full speed (issue 26 row 1) the commanded tilt is held to
    LEE_TILT_MAX and the thrust vector points up."""
    traj = Trajectory.circle(2.0, 1.0, duration_s=20.0)
    near = VehicleState(1.0, traj.sample(1.0).position_ned_m + 0.05, traj.sample(1.0).velocity_ned_m_s,
                        np.array([1.0, 0, 0, 0]), np.zeros(3))  # fmt: skip
    a, b = LeeController(MODEL, {}, DT), LeeController(MODEL, {"LEE_LIMITS": 0}, DT)
    oa, ob = a.update(near, traj), b.update(near, traj)
    assert not a.limited and oa.thrust_n == ob.thrust_n
    np.testing.assert_array_equal(oa.torque_frd_nm, ob.torque_frd_nm)
    far = VehicleState(0.0, np.array([0.0, 0.0, -3.0]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))
    out = a.update(far, Trajectory.circle(2.0, 1.0, center_ned_m=(0.0, 0.0, -3.0), duration_s=20.0))
    assert a.limited
    tilt = math.acos(out.R_desired[2, 2])
    assert tilt == pytest.approx(math.radians(45.0), abs=1e-9)
    unlimited = b.update(far, Trajectory.circle(2.0, 1.0, center_ned_m=(0.0, 0.0, -3.0), duration_s=20.0))
    assert math.acos(unlimited.R_desired[2, 2]) > math.radians(70.0)  # what flipped it
