"""Upload plausibility and setpoint edge cases (autopilot.vehicle.upload_limits, offboard): the
speed and acceleration implied between consecutive upload samples, the upload horizon, the
position-only mask with bit 512, and a fuzz of setpoints and uploads through the commander.

Criteria: physical. A sample that implies a teleport (10 km in 1 ms, 10^7 m/s) or a 2000 m/s^2
kink is refused with a reason naming the parameter and nothing changes; every scenario of
config/scenarios, the paper's 10.5 m/s on a 1 m radius (110 m/s^2 centripetal) and a slow path
8 km from the origin (float32 rounding ~1 mm) are accepted, one sample at a time and as a batch.
Fuzz: no exception escapes, a refused setpoint leaves the commander's trajectory and the
offboard sources untouched, and whatever is accepted is finite.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from setpoints import send_setpoint

from autopilot.laws.types import VehicleState
from autopilot.mavlink import position_target as pt
from autopilot.mavlink.position_target import SetpointFields, decode_setpoint
from autopilot.param_table import make_param_store
from autopilot.vehicle import offboard as ob
from autopilot.vehicle import upload_limits
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.decisions import FlightState, Mode, Outcome
from autopilot.vehicle.offboard import OffboardInput, SetpointError
from gcs_tools.runners.plan import trajectory_samples, upload_samples
from simulator.scenario import list_scenarios, load_scenario

PERIOD = 0.004
POS_VEL_ACC_YAW = pt.IGNORE_YAW_RATE  # 2048
POS_ONLY = pt._VEL_BITS | pt._ACC_BITS | pt.IGNORE_YAW_RATE  # 2552
ARDUPILOT_POS_ONLY = 0b0000111111111000  # 4088: bit 512 set, accelerations ignored
NOW_S = 10.0


def f32(a):
    return np.asarray(a, dtype=np.float32).astype(np.float64)


def circle(radius_m, omega_rad_s, n, dt_s=1e-3, t0_ms=10_001, center=(0.0, 0.0, -3.0)):
    """(t_ms, pos, vel, acc, yaw) of a horizontal circle, float32 as the message carries it."""
    tau = np.arange(n) * dt_s
    a = omega_rad_s * tau
    c = np.array(center)
    pos = c + radius_m * np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    vel = radius_m * omega_rad_s * np.column_stack([-np.sin(a), np.cos(a), np.zeros(n)])
    acc = -radius_m * omega_rad_s**2 * np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    t_ms = t0_ms + np.round(tau * 1e3).astype(np.int64)
    return t_ms, f32(pos), f32(vel), f32(acc), np.zeros(n)


def submit_sample(inp, t_ms, p, v=None, a=None, sender=(255, 190), now=NOW_S, wall=100.0, upload_h=300.0):
    v = (0.0, 0.0, 0.0) if v is None else v
    a = (0.0, 0.0, 0.0) if a is None else a
    f = SetpointFields(int(t_ms), pt.FRAME_LOCAL_NED, POS_VEL_ACC_YAW, *p, *v, *a, 0.0, 0.0)
    sp = decode_setpoint(f, np.array([0.0, 0.0, -3.0]), 0.0)
    return inp.submit(sp, now, wall, PERIOD, 1.0, upload_h, np.array([0.0, 0.0, -3.0]), np.zeros(3), 0.0, sender)


def upload_one_by_one(inp, samples):
    t_ms, pos, vel, acc, _ = samples
    for k in range(len(t_ms)):
        v = None if vel is None else vel[k]
        a = None if acc is None else acc[k]
        assert submit_sample(inp, t_ms[k], pos[k], v, a) == "upload"


# --------------------------------------------------------------------------- implied motion
def test_a_sample_10_km_away_1_ms_later_is_refused_and_changes_nothing():
    inp = OffboardInput()
    submit_sample(inp, 10_100, (0.0, 0.0, -3.0))
    submit_sample(inp, 10_200, (0.1, 0.0, -3.0))
    up, version = inp.upload, inp.upload.version
    with pytest.raises(SetpointError, match="COM_OF_UPL_V"):
        submit_sample(inp, 10_201, (10_000.0 - 1.0, 0.0, -3.0))
    assert inp.upload is up and up.version == version and len(up) == 2
    # the same as a batch (the in-process runner's path)
    t = np.array([10_100, 10_101])
    pos = np.array([[0.0, 0.0, -3.0], [9_999.0, 0.0, -3.0]])
    with pytest.raises(SetpointError, match="COM_OF_UPL_V"):
        OffboardInput().upload_batch(t, pos, np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(2), NOW_S, 300.0)


def test_an_acceleration_kink_is_refused_though_every_speed_is_fine():
    """+10 m/s then -10 m/s around one sample 10 ms apart: 2000 m/s^2, speeds 10 m/s."""
    inp = OffboardInput()
    submit_sample(inp, 10_100, (0.0, 0.0, -3.0))
    submit_sample(inp, 10_110, (0.1, 0.0, -3.0))
    with pytest.raises(SetpointError, match="COM_OF_UPL_A"):
        submit_sample(inp, 10_120, (0.0, 0.0, -3.0))
    assert len(inp.upload) == 2
    submit_sample(inp, 10_120, (0.2, 0.0, -3.0))  # going on straight is fine
    t = np.array([10_100, 10_110, 10_120])
    pos = np.array([[0.0, 0.0, -3.0], [0.1, 0.0, -3.0], [0.0, 0.0, -3.0]])
    with pytest.raises(SetpointError, match="COM_OF_UPL_A"):
        OffboardInput().upload_batch(t, pos, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), NOW_S, 300.0)


@pytest.mark.parametrize("radius_m", [1.0, 2.0])
def test_the_papers_10_5_m_s_circle_passes_also_on_a_1_m_radius(radius_m):
    """10.5 m/s on r = 1 m: 110 m/s^2 centripetal, in the acceleration fields too."""
    samples = circle(radius_m, 10.5 / radius_m, 3000)
    assert np.linalg.norm(samples[3][0]) == pytest.approx(10.5**2 / radius_m, rel=1e-6)
    inp = OffboardInput()
    upload_one_by_one(inp, samples)
    assert len(inp.upload) == 3000
    assert OffboardInput().upload_batch(*samples, NOW_S, 300.0) == 3000


@pytest.mark.parametrize("name", list_scenarios())
def test_every_scenario_upload_passes(name):
    """What `sitl-gcs scenario` and the in-process runner upload (tests/e2e fly these)."""
    scenario = load_scenario(name)
    up = upload_samples(*trajectory_samples(scenario, scenario.duration_s + 1.0), t0_s=0.0, now_s=0.0)
    params = make_param_store()
    assert OffboardInput(params).upload_batch(*up, 0.0, 300.0) == len(up.time_boot_ms)
    inp = OffboardInput(params)
    for k in range(min(len(up.time_boot_ms), 1500)):  # one at a time, as over MAVLink
        p, v, a = up.position_ned_m[k], up.velocity_ned_m_s[k], up.acceleration_ned_m_s2[k]
        f = SetpointFields(int(up.time_boot_ms[k]), pt.FRAME_LOCAL_NED, POS_VEL_ACC_YAW, *p, *v, *a, up.yaw_rad[k], 0.0)
        sp = decode_setpoint(f, np.zeros(3), 0.0)
        assert inp.submit(sp, 0.0, 100.0, PERIOD, 1.0, 300.0, np.zeros(3), np.zeros(3), 0.0, (255, 190)) == "upload"


def test_float32_rounding_far_from_the_origin_is_not_taken_for_motion():
    """A 1 m/s line 8 km out, 1 ms apart: float32 steps of ~1 mm make the raw second difference
    up to ~2000 m/s^2; rounding is allowed for, so it passes."""
    n = 500
    tau = np.arange(n) * 1e-3
    pos = f32(np.column_stack([8000.0 + tau, np.full(n, 3000.0), np.full(n, -50.0)]))
    raw = np.linalg.norm(np.diff(np.diff(pos, axis=0), axis=0), axis=1) / 1e-6
    assert raw.max() > upload_limits.PARAMS[1].default  # the trap is real
    t_ms = 10_001 + np.arange(n)
    vel = np.tile([1.0, 0.0, 0.0], (n, 1))
    assert OffboardInput().upload_batch(t_ms, pos, vel, np.zeros((n, 3)), np.zeros(n), NOW_S, 300.0) == n
    upload_one_by_one(OffboardInput(), (t_ms, pos, vel, np.zeros((n, 3)), None))


def test_the_limits_are_parameters_and_hold_the_fields_too():
    params = make_param_store({"COM_OF_UPL_V": 5.0})
    samples = circle(2.0, 5.25, 100)  # 10.5 m/s
    with pytest.raises(SetpointError, match="velocity field .* COM_OF_UPL_V = 5"):
        OffboardInput(params).upload_batch(*samples, NOW_S, 300.0)
    inp = OffboardInput(params)
    with pytest.raises(SetpointError, match="COM_OF_UPL_V"):
        upload_one_by_one(inp, samples)
    assert inp.upload is None  # the first sample's velocity field was already too fast
    params = make_param_store({"COM_OF_UPL_A": 20.0})
    inp = OffboardInput(params)
    with pytest.raises(SetpointError, match="acceleration field .* COM_OF_UPL_A = 20"):
        submit_sample(inp, 10_100, (0.0, 0.0, -3.0), a=(0.0, 30.0, 0.0))
    slow = (circle(2.0, 5.25, 100)[0], circle(2.0, 5.25, 100)[1], None, None, None)  # positions only
    with pytest.raises(SetpointError, match="implies .* COM_OF_UPL_A = 20"):
        upload_one_by_one(OffboardInput(params), slow)  # 55 m/s^2 implied by the positions


# --------------------------------------------------------------------------- horizon, masks
def test_an_upload_sample_beyond_the_upload_horizon_is_refused_not_live():
    inp = OffboardInput()
    assert submit_sample(inp, 10_100, (1.0, 0.0, -3.0)) == "upload"
    up, version = inp.upload, inp.upload.version
    with pytest.raises(SetpointError, match="beyond COM_OF_UPL_H = 300"):
        submit_sample(inp, 10_000 + 300_001, (1.0, 0.0, -3.0))  # the upload's sender, 1 ms too far
    assert inp.source == "upload" and inp.upload is up and up.version == version and inp.live is None
    assert submit_sample(inp, 10_000 + 300_000, (1.0, 0.0, -3.0)) == "upload"  # the horizon itself
    assert submit_sample(OffboardInput(), 10_000 + 300_001, (1.0, 0.0, -3.0), upload_h=0.0) == "live"  # uploads off


def test_a_client_stamping_with_its_own_clock_far_ahead_is_live_and_said_once():
    """MAVSDK stamps with the machine's uptime, hours ahead of a simulator just started, and
    enters OFFBOARD right after its first setpoint: it must be live at once (PX4 ignores the stamp)."""
    inp = OffboardInput()
    kinds = [submit_sample(inp, 10_619_629 + 50 * k, (0.1 * k, 0.0, -3.0), sender=(245, 190), now=10.0 + 0.05 * k,
                           wall=100.0 + 0.05 * k) for k in range(20)]  # fmt: skip
    assert kinds == ["live"] * 20 and inp.source == "live" and inp.upload is None
    assert inp.events == ["offboard: 245/190 own clock +10610 s: live"]
    inp.events.clear()
    submit_sample(inp, 10_700_000, (0.0, 0.0, -3.0), sender=(245, 190), now=20.0, wall=105.0)  # after silence
    assert len(inp.events) == 1


def test_the_ardupilot_position_only_mask_with_bit_512_is_accepted():
    sp = pt.decode_setpoint(SetpointFields(0, pt.FRAME_LOCAL_NED, ARDUPILOT_POS_ONLY, 1.0, 2.0, -3.0, *[math.nan] * 8))
    np.testing.assert_allclose(sp.position_ned_m, [1, 2, -3])
    assert sp.velocity_ned_m_s is None and sp.acceleration_ned_m_s2 is None and sp.yaw_rad is None
    assert submit_sample(OffboardInput(), 0, (1.0, 2.0, -3.0)) == "live"
    with_acc = ARDUPILOT_POS_ONLY & ~pt._ACC_BITS & ~pt._VEL_BITS  # pos + vel + acc used, bit 512
    with pytest.raises(SetpointError, match="force"):
        pt.decode_setpoint(SetpointFields(0, pt.FRAME_LOCAL_NED, with_acc, 1.0, 2.0, -3.0))


# --------------------------------------------------------------------------- fuzz
_SPECIAL = [math.nan, math.inf, -math.inf, 1e30, -1e30, 3.4e38, 1e-45, 0.0, -0.0, 1e4, 1e4 + 1, 99.0, 101.0, 199.0]
_MASKS = [POS_ONLY, ARDUPILOT_POS_ONLY, POS_VEL_ACC_YAW, 0, 4095, 0xFFFF, 2503, 3527, 512, 2552 | 512, 1 << 20]


def _value(rng: random.Random) -> float:
    r = rng.random()
    if r < 0.3:
        return rng.choice(_SPECIAL)
    if r < 0.8:
        return rng.uniform(-10.0, 10.0)
    return rng.uniform(-1e5, 1e5)


_NAMES = ("x", "y", "z", "vx", "vy", "vz", "afx", "afy", "afz", "yaw", "yaw_rate")
_VALID_MASKS = [POS_ONLY, ARDUPILOT_POS_ONLY, POS_VEL_ACC_YAW, pt._ACC_BITS | pt.IGNORE_YAW_RATE]


def _fields(rng: random.Random, now_ms: int) -> SetpointFields:
    """A plausible setpoint (live or a near upload sample), then often 1-3 fields mutated."""
    values = {n: rng.uniform(-3.0, 3.0) for n in _NAMES}
    kw = {"time_boot_ms": rng.choice([0, now_ms, now_ms + rng.randint(1, 2000)]), "coordinate_frame": 1,
          "type_mask": rng.choice(_VALID_MASKS), **values}  # fmt: skip
    for _ in range(rng.choice([0, 0, 1, 1, 2, 3])):
        key = rng.choice(["time_boot_ms", "coordinate_frame", "type_mask", *_NAMES, *_NAMES])
        if key == "time_boot_ms":
            kw[key] = rng.choice([now_ms + rng.randint(1, 400_000), rng.randint(0, 2**32 - 1), 2**40,
                                  now_ms - rng.randint(1, 5000)])  # fmt: skip
        elif key == "coordinate_frame":
            kw[key] = rng.choice([7, 8, 9, 0, 2, 255, 2**31])
        elif key == "type_mask":
            kw[key] = rng.choice(_MASKS) if rng.random() < 0.7 else rng.randint(0, 0xFFFF)
        else:
            kw[key] = _value(rng)
    return SetpointFields(**kw)


def _snapshot(c: Commander):
    ob_in = c.offboard

    def traj(t):
        return None if t is None else (id(t), t.version, len(t), t.position_ned_m.copy(), t.t_s.copy())

    return c.state, traj(c.trajectory), traj(ob_in.live), traj(ob_in.upload), ob_in.source


def _same(a, b) -> bool:
    if a[0] != b[0] or a[4] != b[4]:
        return False
    for x, y in zip(a[1:4], b[1:4], strict=True):
        if (x is None) != (y is None):
            return False
        if x is not None and not (x[:3] == y[:3] and np.array_equal(x[3], y[3]) and np.array_equal(x[4], y[4])):
            return False
    return True


def test_setpoint_and_upload_fuzz_changes_the_target_only_on_valid_input():
    rng = random.Random(20260110)
    c = Commander(make_param_store(), PERIOD)
    c.set_sim_link(True)
    state = VehicleState(0.0, np.array([0.0, 0.0, -3.0]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))
    c.update(0.0, 0.0, state)
    assert c.arm(0.0, 0.0, state).accepted
    live = SetpointFields(0, pt.FRAME_LOCAL_NED, POS_ONLY, 0.0, 0.0, -3.0)
    assert send_setpoint(c, live, 0.01, 0.01, state).accepted
    assert c.set_mode(0.01, 0.01, state, Mode.OFFBOARD).accepted
    assert c.state is FlightState.OFFBOARD
    accepted = refused = 0
    for k in range(20_000):
        now = 10.0 + k * PERIOD
        wall = 100.0 + k * PERIOD
        before = _snapshot(c)
        if k % 200 == 199:  # now and then a whole batch (the in-process path)
            n = rng.randint(1, 50)
            t_ms = np.sort(int(now * 1000) + np.array([rng.randint(-5, 400_000) for _ in range(n)]))
            arrays = [np.array([[_value(rng) for _ in range(3)] for _ in range(n)]) for _ in range(3)]
            if rng.random() < 0.5:  # a plausible one: slow, near, spaced apart
                t_ms = int(now * 1000) + 1 + 20 * np.arange(n)
                arrays = [np.cumsum(np.array([[rng.uniform(-0.1, 0.1) for _ in range(3)] for _ in range(n)]), axis=0),
                          np.zeros((n, 3)), np.zeros((n, 3))]  # fmt: skip
            c.offboard.clear_upload()
            before = _snapshot(c)
            d = c.upload((t_ms, *arrays, np.array([_value(rng) for _ in range(n)])), now, state)
        else:
            d = send_setpoint(c, _fields(rng, int(now * 1000)), now, wall, state, sender=(rng.randint(1, 3), 190))
        assert d.outcome in (Outcome.ACCEPTED, Outcome.DENIED), d
        if d.accepted:
            accepted += 1
            traj = c.offboard.trajectory()
            assert traj is not None
            for arr in (traj.t_s, traj.position_ned_m, traj.velocity_ned_m_s, traj.acceleration_ned_m_s2, traj.yaw_rad):
                assert np.all(np.isfinite(arr))
            assert np.max(np.abs(traj.position_ned_m)) <= 2 * ob.MAX_POSITION_M
        else:
            refused += 1
            assert d.reason and "Traceback" not in d.reason
            assert _same(before, _snapshot(c)), (k, d.reason)
        c.update(now, wall, state)
        if c.state is not FlightState.OFFBOARD:  # an upload ended or the stream was lost: back in
            assert send_setpoint(c, live, now, wall, state).accepted
            assert c.start_offboard(now, wall, state).accepted
    assert accepted > 5000 and refused > 3000, (accepted, refused)
