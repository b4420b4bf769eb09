"""Tether: the unilateral constraint model vs the paper's eq. (6), derived from mechanics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from simulator.physics.plant import Plant
from sitl_common.airframe import Airframe
from sitl_common.vehicle_config import MotorConfig, VehicleConfig

G = 9.81
M = 4.0
L_T = 2.0
MU1, MU2 = 0.172, 0.0025


def paper_vehicle(**overrides) -> VehicleConfig:
    v = VehicleConfig(
        name="paper-test",
        mass_kg=M,
        inertia_kg_m2=np.diag([0.082, 0.082, 0.149]),
        gravity_m_s2=G,
        airframe=Airframe(arm_length_m=0.315, thrust_coefficient=1.3234e-5, moment_coefficient=1.0697e-7),
        motor=MotorConfig(max_speed_rad_s=1750.0, min_speed_rad_s=0.0, time_constant_s=0.0),
        drag_mu1=MU1,
        drag_mu2=MU2,
        tether_length_m=L_T,
    )
    return dataclasses.replace(v, **overrides)


def tethered(model="constraint", thrust_n=M * G, q_wxyz=(1, 0, 0, 0), **reset):
    """Ideal-wrench vehicle on a tether; by default thrust cancels gravity when level."""
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(thrust_n, (0, 0, 0))
    plant.set_tether(model)
    plant.reset(q_wxyz=q_wxyz, **reset)
    return plant


def quat_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


# --- constraint model ---------------------------------------------------------------------------
def test_high_speed_circle_stays_on_the_sphere_for_60s():
    speed = 10.5  # 5.25 rad/s on r = 2 m, the paper's high-speed case
    plant = tethered(position_ned_m=(L_T, 0, 0), velocity_ned_m_s=(0, speed, 0))
    radii, tensions, speeds = [], [], []
    for _ in range(6000):
        plant.step(10)
        s = plant.state
        radii.append(np.linalg.norm(s.position_ned_m))
        tensions.append(s.tether_tension_n)
        speeds.append(np.linalg.norm(s.velocity_ned_m_s))
        assert s.tether_taut
    assert plant.state.t_s == pytest.approx(60.0)
    assert np.max(np.abs(np.array(radii) - L_T)) < 1e-3
    assert np.min(tensions) >= 0.0
    # the tether alone supplies the centripetal force m v^2 / l, and does no work
    np.testing.assert_allclose(tensions, M * speed**2 / L_T, rtol=1e-3)
    np.testing.assert_allclose(speeds, speed, rtol=1e-3)
    assert abs(plant.state.position_ned_m[2]) < 1e-9


def test_circle_with_drag_slows_down_but_stays_on_the_sphere():
    plant = tethered(position_ned_m=(L_T, 0, 0), velocity_ned_m_s=(0, 10.5, 0))
    plant.set_drag(MU1, MU2)
    plant.step(10_000)
    s = plant.state
    v = np.linalg.norm(s.velocity_ned_m_s)
    assert v < 10.5
    assert abs(np.linalg.norm(s.position_ned_m) - L_T) < 1e-3
    # drag is tangential here, so the tension is still the centripetal force
    assert s.tether_tension_n == pytest.approx(M * v**2 / L_T, rel=1e-3)


def test_pendulum_conserves_energy_and_pulls_three_g_at_the_bottom():
    plant = tethered(thrust_n=0.0, position_ned_m=(L_T, 0, 0))  # horizontal rope, released at rest
    energy0 = 0.0  # at rest at z = 0
    t_max = 0.0
    for _ in range(500):
        plant.step(10)
        s = plant.state
        e = 0.5 * M * s.velocity_ned_m_s @ s.velocity_ned_m_s - M * G * s.position_ned_m[2]
        assert e == pytest.approx(energy0, abs=1e-6 * M * G * L_T)
        assert abs(np.linalg.norm(s.position_ned_m) - L_T) < 1e-6
        t_max = max(t_max, s.tether_tension_n)
    assert t_max == pytest.approx(3 * M * G, rel=2e-4)  # sampled every 10 ms


def test_small_pendulum_swings_at_sqrt_g_over_l():
    v0 = 0.05
    plant = tethered(thrust_n=0.0, position_ned_m=(0, 0, L_T), velocity_ned_m_s=(v0, 0, 0))
    omega = math.sqrt(G / L_T)
    period = 2 * math.pi / omega
    n_quarter = round(period / 4 / plant.dt_s)
    plant.step(n_quarter)
    assert plant.state.position_ned_m[0] == pytest.approx(v0 / omega, rel=1e-3)
    plant.step(n_quarter)
    assert abs(plant.state.position_ned_m[0]) < 2e-3 * v0 / omega


def test_slack_inside_the_sphere():
    plant = tethered(position_ned_m=(1.0, 0, 0), velocity_ned_m_s=(0, 1.0, 0))
    assert plant.state.tether_tension_n == 0.0 and not plant.state.tether_taut
    plant.step(500)
    np.testing.assert_allclose(plant.state.position_ned_m, [1.0, 0.5, 0.0], atol=1e-12)


def test_catch_when_the_rope_goes_taut():
    plant = tethered(position_ned_m=(1.9, 0, 0), velocity_ned_m_s=(1.0, 0.5, 0))
    for _ in range(300):
        plant.step(1)
        if plant.state.tether_taut:
            break
    # the step that reaches the sphere ends on it with no outward radial velocity left: the
    # inextensible rope absorbs it at once (an inelastic catch)
    s = plant.state
    assert 0.09 < s.t_s < 0.11
    assert abs(np.linalg.norm(s.position_ned_m) - L_T) < 1e-12
    assert s.velocity_ned_m_s @ s.position_ned_m / L_T <= 1e-12
    plant.step(200)
    s = plant.state
    assert abs(np.linalg.norm(s.position_ned_m) - L_T) < 1e-9
    # free flight until |x0 + v t| = l, then only the tangential part of v survives, and the
    # rope (no other force acts) keeps that speed; the catch comes at the end of a step
    x0, v0 = np.array([1.9, 0, 0]), np.array([1.0, 0.5, 0])
    a, b, c = v0 @ v0, 2 * x0 @ v0, x0 @ x0 - L_T**2
    t_catch = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    u = (x0 + v0 * t_catch) / L_T
    v_tangential = np.linalg.norm(v0 - (v0 @ u) * u)
    assert np.linalg.norm(s.velocity_ned_m_s) == pytest.approx(v_tangential, abs=np.linalg.norm(v0) * 2e-3)


def test_rope_cannot_push_but_the_paper_formula_does():
    # hanging *above* the anchor, no thrust: the rope goes slack and the vehicle falls
    rope = tethered("constraint", thrust_n=0.0, position_ned_m=(0, 0, -L_T))
    paper = tethered("paper", thrust_n=0.0, position_ned_m=(0, 0, -L_T))
    assert rope.state.tether_tension_n == 0.0
    assert paper.state.tether_tension_n == pytest.approx(-M * G, rel=1e-12)  # eq. (6) pushes up
    rope.step(500)
    paper.step(500)
    assert rope.state.position_ned_m[2] == pytest.approx(-L_T + 0.5 * G * 0.25, abs=1e-9)
    np.testing.assert_allclose(paper.state.position_ned_m, [0, 0, -L_T], atol=1e-9)


# --- paper model vs constraint model ------------------------------------------------------------
@pytest.mark.parametrize("tilt_rad", [0.0, 0.4])
def test_paper_and_constraint_agree_on_the_sphere_with_tangential_velocity_and_no_drag(tilt_rad):
    # tilted about x the thrust has a component along the tether: eq. (6)'s f R e3 . p_t term
    kw = dict(position_ned_m=(L_T, 0, 0), velocity_ned_m_s=(0, 8.0, 0), q_wxyz=quat_about((0, 1, 0), tilt_rad))
    rope, paper = tethered("constraint", **kw), tethered("paper", **kw)
    expected = M * 64.0 / L_T - M * G * math.sin(tilt_rad)  # thrust pulls outward by f sin(tilt)
    assert rope.state.tether_tension_n == pytest.approx(expected, rel=1e-12)
    assert paper.state.tether_tension_n == pytest.approx(expected, rel=1e-12)
    rope.step(200)
    paper.step(200)
    np.testing.assert_allclose(rope.state.position_ned_m, paper.state.position_ned_m, atol=1e-6)
    assert np.linalg.norm(paper.state.position_ned_m) == pytest.approx(L_T, abs=1e-6)


def test_they_differ_by_the_drag_along_the_tether():
    kw = dict(position_ned_m=(L_T, 0, 0), velocity_ned_m_s=(0, 8.0, 0))
    rope, paper = tethered("constraint", **kw), tethered("paper", **kw)
    for p in (rope, paper):
        p.set_drag(MU1, MU2)
        p.set_wind((-6.0, 0.0, 0.0))  # blowing towards the anchor: pushes the vehicle inwards
    va = np.array([6.0, 8.0, 0.0])  # airspeed v - wind
    drag_radial = -(MU1 + MU2 * np.linalg.norm(va)) * va[0]  # eq. (4), outward (+x) component [N]
    assert drag_radial < 0
    assert rope.state.tether_tension_n == pytest.approx(M * 64.0 / L_T + drag_radial, rel=1e-12)
    assert paper.state.tether_tension_n == pytest.approx(M * 64.0 / L_T, rel=1e-12)  # eq. (6) ignores it


def test_they_differ_with_radial_velocity():
    # moving inward: the rope is slack, eq. (6) still pulls with m |v|^2 / |x|
    kw = dict(position_ned_m=(L_T, 0, 0), velocity_ned_m_s=(-1.0, 8.0, 0))
    assert tethered("constraint", **kw).state.tether_tension_n == 0.0
    assert tethered("paper", **kw).state.tether_tension_n == pytest.approx(M * 65.0 / L_T, rel=1e-12)
    # moving outward: the rope catches (|x| = l), eq. (6) keeps x.v constant and lets |x| grow
    kw = dict(position_ned_m=(L_T, 0, 0), velocity_ned_m_s=(1.0, 8.0, 0))
    rope, paper = tethered("constraint", **kw), tethered("paper", **kw)
    rope.step(500)
    paper.step(500)
    assert np.linalg.norm(rope.state.position_ned_m) == pytest.approx(L_T, abs=1e-9)
    assert np.linalg.norm(paper.state.position_ned_m) > L_T + 0.2


def test_they_differ_inside_the_sphere():
    kw = dict(position_ned_m=(1.0, 0, 0), velocity_ned_m_s=(0, 2.0, 0))
    assert tethered("constraint", **kw).state.tether_tension_n == 0.0
    assert tethered("paper", **kw).state.tether_tension_n == pytest.approx(M * 4.0 / 1.0, rel=1e-12)


def test_paper_model_is_zero_at_the_anchor_and_off_is_off():
    paper = tethered("paper", position_ned_m=(0, 0, 0), velocity_ned_m_s=(1.0, 0, 0))
    assert paper.state.tether_tension_n == 0.0
    off = tethered("off", position_ned_m=(5.0, 0, 0))
    assert off.state.tether_tension_n == 0.0 and not off.state.tether_taut
    off.step(100)
    np.testing.assert_allclose(off.state.position_ned_m, [5.0, 0, 0], atol=1e-12)


def test_tether_on_outside_the_sphere_is_rejected():
    plant = tethered("off", position_ned_m=(3.0, 0, 0))
    with pytest.raises(ValueError, match="outside the tether length"):
        plant.set_tether("constraint")
    assert plant.tether_model == "off"
    with pytest.raises(ValueError, match="outside the tether length"):
        tethered("constraint", position_ned_m=(2.5, 0, 0))
    plant.set_tether("constraint", length_m=4.0)
    assert plant.tether_model == "constraint" and plant.tether_length_m == 4.0
