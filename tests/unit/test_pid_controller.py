"""Cascaded PID baseline: kernel, closed-loop physics, integrators, limits, interface."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import DT, MODEL, fly

from autopilot.laws.controllers.pid import PARAMS, PidController, pid_step
from autopilot.laws.controllers.registry import make_controller
from autopilot.laws.so3 import exp_so3, rotation_angle
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from sitl_common.params import ParamError

DEFAULTS = {p.name: p.default for p in PARAMS}
E3 = np.array([0.0, 0.0, 1.0])


def still(t_s=0.0, x=(0.0, 0.0, -1.0), v=(0.0, 0.0, 0.0), R=None, omega=(0.0, 0.0, 0.0)):
    return VehicleState(
        t_s,
        np.array(x, float),
        np.array(v, float),
        np.array([1.0, 0, 0, 0]),
        np.array(omega, float),
        R=None if R is None else np.array(R, float),
    )


def acceleration_setpoint(out, m=MODEL.mass_kg, g=MODEL.gravity_m_s2):
    """a_sp recovered from the output of a vehicle within the tilt limit: f = m |T|,
    b_3d = T / |T|, T = g e3 - a_sp."""
    return g * E3 - out.thrust_n / m * out.R_desired[:, 2]


# ------------------------------------------------------------------------------------ kernel
def test_kernel_matches_its_python_source():
    rng = np.random.default_rng(7)
    gains = np.array([p.default for p in PARAMS])
    J = np.ascontiguousarray(MODEL.inertia_kg_m2)
    mem_a, mem_b = np.zeros(20), np.zeros(20)
    for k in range(4):  # fresh step, then integrating/differencing steps
        x, v, xd, vd, ad, w = (rng.normal(size=3) for _ in range(6))
        R = exp_so3(rng.normal(size=3))
        args = (k * DT, x, v, R, w, xd, vd, ad, rng.uniform(-3, 3), gains, 4.0, 9.81, J, DT)
        for a, b in zip(pid_step(*args, mem_a), pid_step.py_func(*args, mem_b)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(mem_a, mem_b, rtol=1e-12, atol=1e-12)
    assert np.any(mem_a[2:8] != 0.0)  # the integrators were exercised


# ------------------------------------------------------------------------- closed-loop physics
@pytest.mark.parametrize("actuator", ["ideal-wrench", "motors"])
def test_hover_converges_from_one_metre_offset(actuator):
    target = np.array([0.0, 0.0, -2.0])
    ctrl = PidController(MODEL, {}, DT)
    t, e, att = fly(ctrl, Trajectory.hold(target), 8.0, target + [1.0, 0.0, 0.0], actuator=actuator)
    assert e[0] == pytest.approx(1.0)
    # position loop 1.5 1/s behind a 4 1/s velocity loop: ~2 s to get within a few cm
    assert e[t >= 3.0].max() < 0.05
    assert e[-1] < 0.01
    assert att[-1] < 0.01
    assert att.max() < DEFAULTS["PID_TILT_MAX"] + 0.05  # the tilt limit holds (plus the loop's lag)


@pytest.mark.parametrize("actuator", ["ideal-wrench", "motors"])
def test_tracks_low_speed_circle(actuator):
    """Paper case 1 trajectory (r = 2 m, w = pi/4 rad/s), from rest on the circle.

    Velocity and acceleration feed-forward leave only the attitude loops' lag (~0.2 s) acting on
    the rotating centripetal acceleration (1.23 m/s^2 turning at 0.785 rad/s): ~0.2 m/s^2 of
    acceleration error through a position/velocity loop of stiffness ~6 1/s^2 -> a few cm."""
    traj = Trajectory.circle(2.0, math.pi / 4, duration_s=20.0)
    t, e, att = fly(PidController(MODEL, {}, DT), traj, 12.0, (2.0, 0.0, 0.0), actuator=actuator)
    assert e[t >= 6.0].max() < 0.1
    # without the acceleration feed-forward the lag is that of the whole cascade: worse
    t, e_noff, _ = fly(PidController(MODEL, {"PID_ACC_FF": 0.0}, DT), traj, 12.0, (2.0, 0.0, 0.0))
    assert e_noff[t >= 6.0].max() > e[t >= 6.0].max()


def test_velocity_integrator_carries_unmodelled_weight():
    """Plant 10 % heavier than the model: the vertical integrator must supply
    a = -(m_true / m_model - 1) g = -0.981 m/s^2 and the height error must vanish."""
    target = np.array([0.0, 0.0, -2.0])
    ctrl = PidController(MODEL, {}, DT)
    t, e, _ = fly(ctrl, Trajectory.hold(target), 10.0, target, mass_kg=1.1 * MODEL.mass_kg)
    assert e.max() > 0.05  # it did sag at first
    assert e[-1] < 0.01
    assert ctrl.velocity_integrator_m_s2[2] == pytest.approx(-0.1 * MODEL.gravity_m_s2, rel=0.05)


@pytest.mark.parametrize("actuator", ["ideal-wrench", "motors"])
def test_flip_recovery_rights_itself_first_with_thrust_near_idle(actuator):
    """Paper case 3 (178 deg about x, hold at the origin), with either actuator.

    Beyond the tilt limit the collective thrust is cut (to zero at 90 deg): the vehicle rights
    itself first and does not push itself downwards. The rate setpoint is limited to
    PID_RATE_MAX, so the righting takes at least t_r = pi / PID_RATE_MAX = 0.83 s; a free fall that
    long (g t_r^2 / 2 = 3.4 m, g t_r = 8.1 m/s) stopped at a net >= 1 g (the vertical loop asks
    for T_z > 2 g at that speed error, the rotors give 4.1 g) adds (g t_r)^2 / (2 g): the position
    error stays below g t_r^2 = 6.7 m (the unfixed cascade diverged with the ideal actuator and
    fell 18 m with rotors). The velocity integrators learn nothing while the thrust is cut.
    The baseline as published (paper-3 flies it so): PID_ACC_LIMITS 0. With them on the flip is
    recovered the same way, the last centimetres more slowly (measured: 0.11 m left at 6 s with
    rotors, against < 0.1 m)."""
    ctrl = PidController(MODEL, {"PID_ACC_LIMITS": 0}, DT)
    tilt, thrust, vel_i = [], [], []

    def record(state, out):
        tilt.append(math.acos(max(-1.0, min(1.0, state.R[2, 2]))))
        thrust.append(out.thrust_n)
        vel_i.append(ctrl.velocity_integrator_m_s2)

    q0 = (math.cos(math.radians(89.0)), math.sin(math.radians(89.0)), 0.0, 0.0)
    t, e, att = fly(
        ctrl, Trajectory.hold((0.0, 0.0, 0.0)), 6.0, (0.0, 0.0, 0.0), actuator=actuator, q_wxyz=q0, record=record
    )
    tilt, thrust, vel_i = np.array(tilt), np.array(thrust), np.array(vel_i)
    assert att[0] == pytest.approx(math.radians(178.0), abs=1e-6)
    inverted = tilt >= math.pi / 2
    assert inverted[:10].all() and np.all(thrust[inverted] == 0.0)
    np.testing.assert_array_equal(vel_i[tilt > DEFAULTS["PID_TILT_MAX"]], 0.0)
    t_r = math.pi / DEFAULTS["PID_RATE_MAX"]
    g = MODEL.gravity_m_s2
    assert e.max() < g * t_r**2
    assert att[t >= 4.0].max() < 0.1
    # then the slowest mode of the cascade (horizontal velocity integrator: the real root of
    # s^3 + 4 s^2 + 7 s + 1.5, ~ -0.24 1/s) takes the last centimetres
    assert e[-1] < 0.1 and e[-1] < e[t >= 4.0][0]


# ------------------------------------------------------------------------ integrators, limits
@pytest.mark.parametrize("acc_limits", [0, 1])
def test_tilt_limit_and_conditional_integration(acc_limits):
    """Far from the setpoint horizontally the tilt limit clips the acceleration (with the
    acceleration limits on, PID_ACC_HOR_MAX = 15 m/s^2 does first: a 57 deg tilt at 1 g); the
    horizontal integrator must not wind up while its error pushes into either limit."""
    ctrl = PidController(MODEL, {"PID_ACC_LIMITS": acc_limits}, DT)
    traj = Trajectory.hold((50.0, 0.0, -1.0))
    for k in range(200):
        out = ctrl.update(still(k * DT), traj)
    tilt = math.acos(out.R_desired[2, 2])
    if acc_limits:
        a = acceleration_setpoint(out)
        assert math.hypot(a[0], a[1]) == pytest.approx(DEFAULTS["PID_ACC_HOR_MAX"], rel=1e-9)
        assert tilt < DEFAULTS["PID_TILT_MAX"]
    else:
        assert tilt == pytest.approx(DEFAULTS["PID_TILT_MAX"], abs=1e-9)
    np.testing.assert_array_equal(ctrl.velocity_integrator_m_s2[:2], 0.0)


def test_integrators_are_bounded():
    # no limits in the way (89 deg tilt), a persistent velocity error: the integrator saturates
    ctrl = PidController(MODEL, {"PID_TILT_MAX": math.radians(89.0), "PID_VEL_I_MAX": 0.5}, DT)
    traj = Trajectory.hold((0.0, 0.0, -1.0))
    for k in range(500):  # 5 s; e_v = 0.3 m/s at I = 1 1/s^2 reaches 0.5 m/s^2 after 1.7 s
        ctrl.update(still(k * DT, x=(0.0, 0.0, -1.0), v=(-0.3, 0.0, 0.0), omega=(0.5, 0.0, 0.0)), traj)
    assert ctrl.velocity_integrator_m_s2[0] == pytest.approx(0.5)
    assert ctrl.rate_integrator_rad_s2[0] == pytest.approx(-DEFAULTS["PID_RATE_I_MAX"])


def test_reset_clears_integrators():
    ctrl = PidController(MODEL, {}, DT)
    traj = Trajectory.hold((0.0, 0.0, -1.0))
    for k in range(20):
        ctrl.update(still(k * DT, v=(-0.3, 0.2, 0.1), omega=(0.2, -0.1, 0.3)), traj)
    assert np.all(ctrl.velocity_integrator_m_s2 != 0.0) and np.all(ctrl.rate_integrator_rad_s2 != 0.0)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.velocity_integrator_m_s2, 0.0)
    np.testing.assert_array_equal(ctrl.rate_integrator_rad_s2, 0.0)
    s = still(1.0, v=(-0.3, 0.2, 0.1), omega=(0.2, -0.1, 0.3))
    np.testing.assert_array_equal(
        ctrl.update(s, traj).torque_frd_nm, PidController(MODEL, {}, DT).update(s, traj).torque_frd_nm
    )


def test_derivative_acts_on_measurement_not_on_setpoint():
    """A setpoint jump between two periods changes a_sp only through the P path
    (K_v K_p dx): no derivative kick. A measured velocity change does go through D."""
    gains = {"PID_VEL_XY_I": 0.0, "PID_VEL_Z_I": 0.0, "PID_VEL_XY_D": 0.2}
    ctrl = PidController(MODEL, gains, DT)
    a0 = acceleration_setpoint(ctrl.update(still(0.0), Trajectory.hold((0.0, 0.0, -1.0))))
    a1 = acceleration_setpoint(ctrl.update(still(DT), Trajectory.hold((0.1, 0.0, -1.0))))
    kv, kp = DEFAULTS["PID_VEL_XY_P"], DEFAULTS["PID_POS_XY_P"]
    np.testing.assert_allclose(a1 - a0, [kv * kp * 0.1, 0.0, 0.0], atol=1e-9)
    # the measured velocity steps by 0.1 m/s: D adds -K_d * (filtered dv/dt)
    a2 = acceleration_setpoint(ctrl.update(still(2 * DT, v=(0.1, 0.0, 0.0)), Trajectory.hold((0.1, 0.0, -1.0))))
    tau_f = 1.0 / (2.0 * math.pi * DEFAULTS["PID_D_LPF_HZ"])
    dv_dt_filtered = DT / (tau_f + DT) * (0.1 / DT)
    np.testing.assert_allclose(a2 - a1, [-kv * 0.1 - 0.2 * dv_dt_filtered, 0.0, 0.0], atol=1e-9)


def test_rate_loop_torque_is_inertia_times_rate_pid_plus_gyroscopic_term():
    ctrl = PidController(MODEL, {"PID_RATE_I": 0.0, "PID_YAWRATE_I": 0.0, "PID_RATE_D": 0.0}, DT)
    traj = Trajectory.hold((0.0, 0.0, -1.0))
    w = np.array([0.3, -0.2, 0.5])
    out = ctrl.update(still(0.0, omega=w), traj)  # level and on the setpoint: rate setpoint 0
    J = MODEL.inertia_kg_m2
    kp = np.array([DEFAULTS["PID_RATE_P"], DEFAULTS["PID_RATE_P"], DEFAULTS["PID_YAWRATE_P"]])
    np.testing.assert_allclose(out.torque_frd_nm, J @ (-kp * w) + np.cross(w, J @ w), atol=1e-12)


# ------------------------------------------------------------------------ interface behaviour
def test_output_fields():
    traj = Trajectory.circle(2.0, math.pi / 4, duration_s=20.0)
    ctrl = make_controller("pid", MODEL, {}, DT)
    assert isinstance(ctrl, PidController)
    R = exp_so3(np.array([0.1, -0.2, 0.3]))
    out = ctrl.update(still(1.5, x=(2.0, 0.5, 0.1), R=R), traj)
    ref = traj.sample(1.5)
    np.testing.assert_allclose(out.x_ref_ned_m, ref.position_ned_m)
    assert out.t1_s == 1.5
    assert out.att_err_rad == pytest.approx(rotation_angle(R.T @ out.R_desired), abs=1e-12)
    np.testing.assert_allclose(out.R_desired.T @ out.R_desired, np.eye(3), atol=1e-12)
    # velocity setpoint = feed-forward + position P
    kp = np.array([DEFAULTS["PID_POS_XY_P"]] * 2 + [DEFAULTS["PID_POS_Z_P"]])
    np.testing.assert_allclose(
        out.v_desired_ned_m_s, ref.velocity_ned_m_s + kp * (ref.position_ned_m - [2.0, 0.5, 0.1]), atol=1e-12
    )
    # heading: b_1d = [cos 0, sin 0, 0] lies in the plane of body x and z of R_d
    assert out.R_desired[:, 1] @ np.array([1.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)


def test_hover_at_the_setpoint_asks_for_weight_and_no_torque():
    out = PidController(MODEL, {}, DT).update(still(), Trajectory.hold((0.0, 0.0, -1.0)))
    assert out.thrust_n == pytest.approx(MODEL.mass_kg * MODEL.gravity_m_s2)
    np.testing.assert_allclose(out.torque_frd_nm, 0.0, atol=1e-12)


def test_configure_rereads_gains_and_rejects_bad_values():
    ctrl = PidController(MODEL, {}, DT)
    traj = Trajectory.hold((1.0, 0.0, -1.0))
    v1 = ctrl.update(still(0.0), traj).v_desired_ned_m_s
    ctrl.configure({"PID_POS_XY_P": 0.5})
    v2 = ctrl.update(still(DT), traj).v_desired_ned_m_s
    assert v1[0] == pytest.approx(DEFAULTS["PID_POS_XY_P"]) and v2[0] == pytest.approx(0.5)
    with pytest.raises(ParamError, match="PID_TILT_MAX"):
        ctrl.configure({"PID_POS_XY_P": 2.0, "PID_TILT_MAX": 2.0})
    assert ctrl.update(still(2 * DT), traj).v_desired_ned_m_s[0] == pytest.approx(0.5)  # unchanged
    assert all(p.name.startswith("PID_") and len(p.name) <= 16 and p.description for p in PARAMS)


def test_within_the_acceleration_limits_the_cascade_is_unchanged_bit_for_bit_and_beyond_them_held():
    """PID_ACC_LIMITS acts only where a limit is reached: near the reference the limited cascade
    returns exactly the unlimited command (and the same memory); 2 m off at full speed the
    horizontal acceleration set-point is held to PID_ACC_HOR_MAX (issue 26)."""
    traj = Trajectory.circle(2.0, 1.0, duration_s=20.0)
    a, b = PidController(MODEL, {}, DT), PidController(MODEL, {"PID_ACC_LIMITS": 0}, DT)
    for k in range(50):
        t = 1.0 + k * DT
        ref = traj.sample(t)
        s = VehicleState(t, ref.position_ned_m + 0.05, ref.velocity_ned_m_s, np.array([1.0, 0, 0, 0]), np.zeros(3))
        oa, ob = a.update(s, traj), b.update(s, traj)
        assert oa.thrust_n == ob.thrust_n
        np.testing.assert_array_equal(oa.torque_frd_nm, ob.torque_frd_nm)
        np.testing.assert_array_equal(oa.R_desired, ob.R_desired)
    np.testing.assert_array_equal(a._mem, b._mem)
    lim = PidController(MODEL, {"PID_ACC_HOR_MAX": 3.0}, DT)
    off = PidController(MODEL, {"PID_ACC_HOR_MAX": 3.0, "PID_ACC_LIMITS": 0}, DT)
    far = still(x=(0.0, 0.0, -3.0))
    circle = Trajectory.circle(2.0, 1.0, center_ned_m=(0.0, 0.0, -3.0), duration_s=20.0)
    a_lim = acceleration_setpoint(lim.update(far, circle))
    a_off = acceleration_setpoint(off.update(far, circle))
    assert math.hypot(a_lim[0], a_lim[1]) == pytest.approx(3.0, rel=1e-9)
    assert math.hypot(a_off[0], a_off[1]) > 5.0  # what the limit held
    up = PidController(MODEL, {"PID_ACC_UP_MAX": 2.0}, DT)
    a_up = acceleration_setpoint(up.update(still(x=(0.0, 0.0, 0.0)), Trajectory.hold((0.0, 0.0, -5.0))))
    assert a_up[2] == pytest.approx(-2.0, rel=1e-9)


def test_scenario_runs_fly_pid_as_published():
    from gcs_tools.runners.plan import SCENARIO_PARAMS

    assert SCENARIO_PARAMS["PID_ACC_LIMITS"] == 0 and DEFAULTS["PID_ACC_LIMITS"] == 1
