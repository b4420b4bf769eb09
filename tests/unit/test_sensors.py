"""The simulator's sensors (simulator/sensors): noise statistics at their rate, the bias random
walk's growth, rates on the physics grid, GPS latency measured on the stream, PX4's units in
HIL_GPS, every failure type doing what it says, determinism with a seed."""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

import simulator.hil_values as hv
from simulator.sensors import failures as F
from simulator.sensors.baro import BARO_WRONG_OFFSET_M, isa_pressure_hpa
from simulator.sensors.gps import GpsReading
from simulator.sensors.params import IDEAL, REALISTIC
from simulator.sensors.suite import FIELDS_ACCEL, FIELDS_BARO, FIELDS_FRESH_ALL, FIELDS_GYRO, FIELDS_MAG, SensorSuite
from simulator.session import create_session
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane, earth_field_ned_gauss
from sitl_common.hil_codec import codecs
from sitl_common.vehicle_config import load_vehicle

PHYSICS_HZ = 1000.0
LTP = LocalTangentPlane.at(DEFAULT_HOME)
UNIT_BITS = {F.UNIT_GYRO: FIELDS_GYRO, F.UNIT_ACCEL: FIELDS_ACCEL, F.UNIT_MAG: FIELDS_MAG, F.UNIT_BARO: FIELDS_BARO}


def suite(spe=4, **params):
    return SensorSuite({**IDEAL, **params}, PHYSICS_HZ, spe, DEFAULT_HOME)


def truth(t):
    """A moving truth: every reading has something that changes with t."""
    yaw = 0.5 * t
    return dict(
        specific_force_frd=(0.1 * t, 0.0, -9.8),
        omega_frd=(t, 2.0 * t, -t),
        q_wxyz=(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)),
        alt_amsl_m=DEFAULT_HOME[2] + t,
        pos_ned=(2.0 * t, 0.0, -t),
        vel_ned=(2.0, 0.0, -1.0),
    )


def run(s, t_end_s, t_start_s=0.0, spe=4, fixed=None):
    """Sample every exchange in [t_start, t_end); rows of (t, bits, accel, gyro, mag, baro, gps)."""
    rows = []
    for step in range(int(round(t_start_s * PHYSICS_HZ)), int(round(t_end_s * PHYSICS_HZ)), spe):
        t = step / PHYSICS_HZ
        s.sample(step, t, **(fixed or truth(t)))
        rows.append((t, s.fields_updated, s.accel, s.gyro, s.mag, s.baro, s.gps))
    return rows


STILL = dict(
    specific_force_frd=(0.0, 0.0, 0.0),
    omega_frd=(0.0, 0.0, 0.0),
    q_wxyz=(1.0, 0.0, 0.0, 0.0),
    alt_amsl_m=DEFAULT_HOME[2],
    pos_ned=(0.0, 0.0, 0.0),
    vel_ned=(0.0, 0.0, 0.0),
)


# --- ideal: the truth, at the rates --------------------------------------------------------------
def test_ideal_sensors_publish_the_truth_at_their_rates():
    s = suite()
    rows = run(s, 1.0)
    for t, bits, accel, gyro, *_ in rows:
        tr = truth(t)
        assert accel == tr["specific_force_frd"] and gyro == tr["omega_frd"]  # exactly, every exchange
        assert bits & (FIELDS_ACCEL | FIELDS_GYRO) == FIELDS_ACCEL | FIELDS_GYRO and not bits & 0x400
    assert rows[0][1] == FIELDS_FRESH_ALL  # at t = 0 every sensor is fresh
    assert sum(1 for r in rows if r[1] & FIELDS_MAG) == 100 and sum(1 for r in rows if r[1] & FIELDS_BARO) == 50
    fixes = [(t, g) for t, *_, g in rows if g is not None]
    assert [round(t, 6) for t, _ in fixes] == [round(0.1 * k, 6) for k in range(10)]  # 10 Hz, on the grid
    for t, g in fixes:
        n, e, d = LTP.to_ned(g.lat_deg, g.lon_deg, g.alt_m)
        assert (n, e, d) == pytest.approx(truth(t)["pos_ned"], abs=1e-6) and g.vn_m_s == 2.0
        assert (g.fix_type, g.satellites, g.eph_m) == (3, 10, 0.01)
    # a stale compass field holds the last fresh reading
    for prev, row in zip(rows, rows[1:]):
        if not row[1] & FIELDS_MAG:
            assert row[4] == prev[4]


def test_the_field_bits_are_the_contracts():
    from sitl_common import hil

    assert (FIELDS_ACCEL, FIELDS_GYRO, FIELDS_MAG, FIELDS_BARO) == (
        hil.SENSOR_FIELDS_ACCEL, hil.SENSOR_FIELDS_GYRO, hil.SENSOR_FIELDS_MAG, hil.SENSOR_FIELDS_BARO,
    )  # fmt: skip
    assert FIELDS_FRESH_ALL == hil.SENSOR_FIELDS_ALL & ~0x400  # all but the differential pressure
    assert mavlink2.HIL_SENSOR_UPDATED_ABS_PRESSURE == 0x200 and mavlink2.HIL_SENSOR_UPDATED_TEMPERATURE == 0x1000


def test_the_compass_reads_the_home_field_in_body_axes():
    field = earth_field_ned_gauss(*DEFAULT_HOME[:2])
    s = suite()
    s.sample(0, 0.0, **STILL)
    assert s.mag == pytest.approx(field, abs=1e-12)
    yawed = dict(STILL, q_wxyz=(math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))  # nose east
    s.sample(12, 0.012, **yawed)
    assert s.mag == pytest.approx((field[1], -field[0], field[2]), abs=1e-12)  # x east, y south
    # the dipole: 0.3 gauss at the equator, twice and vertical at the geomagnetic pole
    assert math.hypot(*earth_field_ned_gauss(0.0, 0.0)) == pytest.approx(0.298, rel=0.02)
    assert earth_field_ned_gauss(80.65, -72.68) == pytest.approx((0.0, 0.0, 0.596), abs=1e-9)


# --- noise statistics at the rate ----------------------------------------------------------------
@pytest.mark.parametrize("spe", [4, 1])  # 250 Hz and 1 kHz exchanges
def test_imu_white_noise_std_is_density_times_sqrt_rate(spe):
    rate = PHYSICS_HZ / spe
    s = suite(spe, SIM_GYR_NOISE=REALISTIC["SIM_GYR_NOISE"], SIM_ACC_NOISE=REALISTIC["SIM_ACC_NOISE"])
    rows = run(s, 20000 * spe / PHYSICS_HZ, spe=spe, fixed=STILL)
    gyro, accel = np.array([r[3] for r in rows]), np.array([r[2] for r in rows])
    for x, density in ((gyro, REALISTIC["SIM_GYR_NOISE"]), (accel, REALISTIC["SIM_ACC_NOISE"])):
        want = density * math.sqrt(rate)
        np.testing.assert_allclose(x.std(axis=0), want, rtol=0.1)
        assert np.all(np.abs(x.mean(axis=0)) < 5 * want / math.sqrt(len(x)))  # zero mean: no bias


def test_bias_random_walk_grows_with_the_square_root_of_time():
    rw = 1e-3
    s = suite(SIM_GYR_BIAS_RW=rw)
    b = np.array([r[3] for r in run(s, 400.0, fixed=STILL)])  # no white noise: the reading is the bias
    assert np.all(b[0] != 0.0)
    for tau_s in (0.1, 1.0, 10.0):
        k = int(round(tau_s * 250))
        inc = (b[k::k] - b[:-k:k]).ravel()
        assert inc.std() == pytest.approx(rw * math.sqrt(tau_s), rel=0.1), tau_s


def test_scale_error_multiplies_the_truth():
    s = suite(SIM_GYR_SCALE=0.02, SIM_ACC_SCALE=-0.01)
    s.sample(0, 0.0, **dict(STILL, omega_frd=(1.0, -2.0, 0.5), specific_force_frd=(0.0, 3.0, -9.8)))
    assert s.gyro == pytest.approx((1.02, -2.04, 0.51)) and s.accel == pytest.approx((0.0, 2.97, -9.702))


def test_baro_noise_drift_and_compass_noise():
    s = suite(SIM_BARO_NOISE=0.5, SIM_BARO_DRIFT=0.1, SIM_MAG_NOISE=0.01)
    rows = run(s, 100.0, fixed=STILL)
    baro = [(t, b) for t, bits, *_, b, _ in rows if bits & FIELDS_BARO]
    assert len(baro) == 5000
    err = np.array([b[1] - DEFAULT_HOME[2] - 0.1 * t for t, b in baro])
    assert err.std() == pytest.approx(0.5, rel=0.1) and abs(err.mean()) < 0.05  # the drift is 0.1 m/s
    assert all(b[0] == isa_pressure_hpa(b[1]) for _, b in baro)  # the pressure of that altitude
    mag = np.array([r[4] for r in rows if r[1] & FIELDS_MAG])
    np.testing.assert_allclose(mag.std(axis=0), 0.01, rtol=0.1)


def test_gps_noise_and_claimed_accuracy():
    s = suite(SIM_GPS_RATE=100.0, SIM_GPS_NOISE_H=0.5, SIM_GPS_NOISE_V=1.0, SIM_GPS_VNOISE=0.05)
    fixes = [r[6] for r in run(s, 30.0, fixed=STILL) if r[6] is not None]
    assert len(fixes) == 3000
    ned = np.array([LTP.to_ned(g.lat_deg, g.lon_deg, g.alt_m) for g in fixes])
    vel = np.array([(g.vn_m_s, g.ve_m_s, g.vd_m_s) for g in fixes])
    np.testing.assert_allclose(ned.std(axis=0), (0.5, 0.5, 1.0), rtol=0.1)
    np.testing.assert_allclose(vel.std(axis=0), 0.05, rtol=0.1)
    assert (fixes[0].eph_m, fixes[0].epv_m) == (0.5, 1.0)


# --- GPS: rate, latency, on/off, PX4's units -----------------------------------------------------
@pytest.mark.parametrize("lag_ms", [0.0, 100.0, 150.0])
def test_gps_latency_measured_on_the_stream(lag_ms):
    """North moves at 2 m/s: a fix reporting n was the truth at n / 2; its latency is the time it
    arrives minus that, the lag rounded up to the 4 ms exchange."""
    s = suite(SIM_GPS_LAG_MS=lag_ms)
    fixes = [(t, g) for t, *_, g in run(s, 5.0) if g is not None]
    assert len(fixes) == 50 and np.allclose(np.diff([t for t, _ in fixes]), 0.1)
    latency = [t - LTP.to_ned(g.lat_deg, g.lon_deg, g.alt_m)[0] / 2.0 for t, g in fixes if t > lag_ms / 1000]
    assert min(latency) >= lag_ms / 1000 - 1e-6 and max(latency) < lag_ms / 1000 + 0.004


def test_gps_off_sends_no_fix_and_the_suite_follows_its_parameters():
    store = dict(IDEAL, SIM_GPS_ENABLE=0)
    s = SensorSuite(store, PHYSICS_HZ, 4, DEFAULT_HOME)
    assert all(r[6] is None for r in run(s, 1.0))
    store["SIM_GPS_ENABLE"], store["SIM_GPS_RATE"] = 1, 5.0
    s.configure(store)
    assert sum(r[6] is not None for r in run(s, 3.0, 1.0)) == 10


def test_hil_gps_carries_px4s_units():
    fix = GpsReading(*LTP.to_geodetic(100.0, 50.0, -20.0), 3.0, 4.0, -1.0, 0.5, 1.2, 3, 12)
    values = hv.gps_values(123_456, fix)
    frame = codecs(1, 25)["HIL_GPS"].pack(0, *values)
    (msg,) = mavlink2.MAVLink(None).parse_buffer(frame)
    lat, lon, alt = LTP.to_geodetic(100.0, 50.0, -20.0)
    assert msg.get_type() == "HIL_GPS" and msg.time_usec == 123_456
    assert (msg.lat, msg.lon, msg.alt) == (round(lat * 1e7), round(lon * 1e7), 508_000)  # degE7, mm AMSL
    assert (msg.eph, msg.epv) == (50, 120)  # cm
    assert (msg.vel, msg.vn, msg.ve, msg.vd) == (500, 300, 400, -100)  # cm/s
    assert msg.cog == round(math.degrees(math.atan2(4.0, 3.0)) * 100)  # cdeg
    assert (msg.fix_type, msg.satellites_visible, msg.id, msg.yaw) == (3, 12, 0, 0)
    west = hv.gps_values(0, fix._replace(vn_m_s=0.0, ve_m_s=-1.0))
    assert west[10] == 27000  # course 270 deg, in [0, 360)


# --- failures ------------------------------------------------------------------------------------
SENSOR_UNITS = (F.UNIT_GYRO, F.UNIT_ACCEL, F.UNIT_MAG, F.UNIT_BARO, F.UNIT_GPS)


def fresh(row, unit):
    return row[6] is not None if unit == F.UNIT_GPS else bool(row[1] & UNIT_BITS[unit])


def reading(row, unit):
    return {F.UNIT_GYRO: row[3], F.UNIT_ACCEL: row[2], F.UNIT_MAG: row[4], F.UNIT_BARO: row[5], F.UNIT_GPS: row[6]}[
        unit
    ]


RATE = {F.UNIT_GYRO: 250, F.UNIT_ACCEL: 250, F.UNIT_MAG: 100, F.UNIT_BARO: 50, F.UNIT_GPS: 10}


def injected(unit, ftype, instance=1, t_s=2.0):
    s = suite()
    before = run(s, 1.0)
    assert s.inject(unit, ftype, instance) is None
    return s, before, run(s, 1.0 + t_s, 1.0)


@pytest.mark.parametrize("unit", SENSOR_UNITS)
def test_off_then_ok(unit):
    s, before, rows = injected(unit, F.OFF, instance=0)
    assert s.active_failures() == [(unit, F.OFF, 1)]
    assert not any(fresh(r, unit) for r in rows)
    others = [u for u in SENSOR_UNITS if u != unit]
    assert all(sum(fresh(r, u) for r in rows) == 2 * RATE[u] for u in others)  # the others go on
    assert s.inject(unit, F.OK, 1) is None and s.active_failures() == []
    assert sum(fresh(r, unit) for r in run(s, 4.0, 3.0)) == RATE[unit]


@pytest.mark.parametrize("unit", SENSOR_UNITS)
def test_stuck_repeats_the_last_reading(unit):
    s, before, rows = injected(unit, F.STUCK)
    last = [reading(r, unit) for r in before if fresh(r, unit)][-1]
    got = [reading(r, unit) for r in rows if fresh(r, unit)]
    assert len(got) == 2 * RATE[unit] and all(g == last for g in got)


@pytest.mark.parametrize("unit", SENSOR_UNITS)
def test_garbage_is_random_finite_and_fresh(unit):
    s, before, rows = injected(unit, F.GARBAGE)
    got = [reading(r, unit) for r in rows if fresh(r, unit)]
    assert len(got) == 2 * RATE[unit]
    x = np.array([list(g)[:3] for g in got], dtype=float)
    assert np.isfinite(x).all() and len({tuple(r) for r in x}) == len(x)
    truth_spread = np.array([list(reading(r, unit))[:3] for r in before if fresh(r, unit)], dtype=float).std(axis=0)
    assert np.all(x.std(axis=0) > 10 * truth_spread + 1e-3)  # far wider than the truth's motion


WRONG = {
    F.UNIT_GYRO: lambda ok, bad: np.allclose(np.subtract(bad, ok), 0.1),
    F.UNIT_ACCEL: lambda ok, bad: np.allclose(np.subtract(bad, ok), 1.0),
    F.UNIT_MAG: lambda ok, bad: np.allclose(bad, (-ok[0], -ok[1], ok[2])),
    F.UNIT_BARO: lambda ok, bad: math.isclose(bad[1] - ok[1], BARO_WRONG_OFFSET_M) and bad[0] < ok[0],
    F.UNIT_GPS: lambda ok, bad: math.isclose(
        LTP.to_ned(bad.lat_deg, bad.lon_deg, bad.alt_m)[0] - LTP.to_ned(ok.lat_deg, ok.lon_deg, ok.alt_m)[0],
        20.0,
        abs_tol=1e-6,
    ),
}


@pytest.mark.parametrize("unit", SENSOR_UNITS)
def test_wrong_is_a_constant_error(unit):
    good, bad = suite(), suite()
    assert bad.inject(unit, F.WRONG, 0) is None
    rows_ok, rows_bad = run(good, 2.0), run(bad, 2.0)
    pairs = [(reading(a, unit), reading(b, unit)) for a, b in zip(rows_ok, rows_bad) if fresh(a, unit)]
    assert len(pairs) == 2 * RATE[unit] and all(fresh(b, unit) for b in rows_bad if fresh(b, unit))
    assert all(WRONG[unit](ok, wrong) for ok, wrong in pairs)


@pytest.mark.parametrize("unit", SENSOR_UNITS)
def test_slow_divides_the_rate_by_ten(unit):
    s, _, rows = injected(unit, F.SLOW, t_s=10.0)
    assert sum(fresh(r, unit) for r in rows) == 10 * RATE[unit] // F.SLOW_FACTOR


@pytest.mark.parametrize("unit", SENSOR_UNITS)
def test_delayed_adds_latency(unit):
    """The truth moves linearly in t: a reading delayed by d equals the healthy reading d earlier."""
    d = F.DELAYED_S[unit]
    healthy = {round(r[0], 6): reading(r, unit) for r in run(suite(), 4.0) if fresh(r, unit)}
    s, _, rows = injected(unit, F.DELAYED)
    got = [(r[0], reading(r, unit)) for r in rows if fresh(r, unit) and r[0] >= 1.0 + d]
    assert len(got) > 5
    for t, value in got:
        want = healthy[round(t - d, 6)] if unit != F.UNIT_MAG else None
        if unit == F.UNIT_MAG:  # the compass is sampled on its own grid: compare with the truth d earlier
            s2 = suite()
            s2.sample(0, 0.0, **truth(t - d))
            want = s2.mag
        assert value == pytest.approx(want, abs=1e-9), t


@pytest.mark.parametrize("unit", SENSOR_UNITS)
def test_intermittent_drops_about_half(unit):
    s, _, rows = injected(unit, F.INTERMITTENT, t_s=20.0)
    n, total = sum(fresh(r, unit) for r in rows), 20 * RATE[unit]
    assert abs(n / total - F.INTERMITTENT_DROP) < 4 * math.sqrt(0.25 / total) + 1e-9


@pytest.mark.parametrize(
    "args, words",
    [
        ((5, 1, 0), "unit 5 is not a simulated sensor"),
        ((101, 1, 0), "unit 101 is not a simulated sensor"),
        ((0, 8, 0), "failure type 8 unknown"),
        ((4, 1, 2), "gps instance 2: this simulator has one"),
        ((4, 1, -1), "instance -1"),
        ((0, math.nan, 0), "not an integer"),
        ((0, 1.5, 0), "not an integer"),
        ((math.inf, 1, 0), "not an integer"),
        (("x", 1, 0), "not a number"),
    ],
)
def test_what_is_not_implemented_gets_a_reason_and_changes_nothing(args, words):
    s = suite()
    assert words in s.inject(*args) and s.active_failures() == []


def test_a_new_failure_replaces_the_old_and_float_codes_are_taken():
    s = suite()
    assert s.inject(4.0, 1.0, 1.0) is None and s.inject(3, 2, 0) is None and s.inject(4, 5, 1) is None
    assert sorted(s.active_failures()) == [(F.UNIT_BARO, F.STUCK, 1), (F.UNIT_GPS, F.SLOW, 1)]
    assert F.describe(4, 5) == "gps slow"


# --- determinism ---------------------------------------------------------------------------------
def test_same_seed_same_readings_other_seed_other_readings_streams_independent():
    a, b = suite(**{**REALISTIC, "SIM_SENS_SEED": 3}), suite(**{**REALISTIC, "SIM_SENS_SEED": 3})
    c = suite(**{**REALISTIC, "SIM_SENS_SEED": 4})
    ra, rb, rc = run(a, 2.0), run(b, 2.0), run(c, 2.0)
    assert ra == rb and [r[3] for r in ra] != [r[3] for r in rc]
    # the GPS's settings do not change the IMU's noise (one stream per sensor)
    d = suite(**{**REALISTIC, "SIM_SENS_SEED": 3, "SIM_GPS_NOISE_H": 3.0, "SIM_GPS_ENABLE": 0})
    assert [r[2:4] for r in run(d, 2.0)] == [r[2:4] for r in ra]


def test_session_measure_is_deterministic_and_repeatable_within_a_step():
    vehicle = load_vehicle()

    def flight(seed):
        s = create_session(vehicle, sensors={**REALISTIC, "SIM_SENS_SEED": seed})
        out = []
        for _ in range(100):
            m1, m2 = s.measure(), s.measure()  # a second measure() at the same step changes nothing
            assert (m1.accel_frd_m_s2, m1.gps) == (m2.accel_frd_m_s2, m2.gps)
            out.append((m1.accel_frd_m_s2, m1.gyro_frd_rad_s, m1.mag_frd_gauss, m1.abs_pressure_hpa, m1.gps))
            s.advance()
        return out, s

    (one, s), (two, _) = flight(5), flight(5)
    assert one == two and one != flight(6)[0]
    assert s.sensors.inject(F.UNIT_GPS, F.OFF, 1) is None and s.params["SIM_GPS_LAG_MS"] == 100.0
    s.set_param("SIM_GPS_ENABLE", 0)  # a parameter change reaches the suite
    assert not s.sensors.gps_enabled


# --- the scenario key and the command line -------------------------------------------------------
SCENARIO = """
duration_s: 2
initial: {position_ned: [0, 0, -1]}
trajectory: {type: hold, position_ned: [0, 0, -1]}
"""


def _load(tmp_path, text):
    from simulator.scenario import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO + text)
    return load_scenario(path)


def test_scenario_sensors_become_the_sim_parameters(tmp_path):
    from simulator.sim_params import initial_values

    vehicle = load_vehicle()
    assert _load(tmp_path, "").sensors == ()  # today's files: ideal
    assert dict(_load(tmp_path, "sensors: realistic").sensors) == REALISTIC
    assert dict(_load(tmp_path, "sensors: ideal").sensors) == IDEAL
    mixed = _load(tmp_path, "sensors: {base: realistic, gps_lag_ms: 200, gps: false, seed: 7, gyro_noise: 1.0e-3}")
    values = initial_values(vehicle, mixed)
    assert (values["SIM_GPS_LAG_MS"], values["SIM_GPS_ENABLE"], values["SIM_SENS_SEED"]) == (200.0, 0, 7)
    assert values["SIM_GYR_NOISE"] == 1e-3 and values["SIM_ACC_NOISE"] == REALISTIC["SIM_ACC_NOISE"]
    issue = _load(
        tmp_path, "sensors: {gyro_noise: 2.0e-4, accel_noise: 2.0e-3, gps_noise_m: 0.5, gps_lag_ms: 100, seed: 1}"
    )
    s = create_session(vehicle, issue)
    assert (s.params["SIM_GPS_NOISE_H"], s.params["SIM_GYR_BIAS_RW"], s.sensors.seed) == (0.5, 0.0, 1)
    over = create_session(vehicle, issue, sensors={"SIM_SENS_SEED": 9})  # sitl-sim --seed over the file
    assert over.sensors.seed == 9 and over.params["SIM_GPS_LAG_MS"] == 100.0


@pytest.mark.parametrize(
    "text, words",
    [
        ("sensors: noisy", "s.yaml: sensors: must be ideal, realistic or a mapping of sensor keys, got 'noisy'"),
        ("sensors: 3", "s.yaml: sensors: must be ideal, realistic"),
        ("sensors: {gyro_nois: 1.0}", "s.yaml: sensors.gyro_nois: unknown key (allowed: base, gyro_noise,"),
        ("sensors: {base: noisy}", "s.yaml: sensors.base:"),
        ("sensors: {seed: 1.5}", "s.yaml: sensors.seed: must be an integer, got 1.5"),
        ("sensors: {gps: 1}", "s.yaml: sensors.gps: must be true or false"),
        ("sensors: {gps_lag_ms: -5}", "s.yaml: sensors.gps_lag_ms: must be >= 0, got -5"),
        ("sensors: {gps_lag_ms: 5000}", "s.yaml: sensors.gps_lag_ms: must be <= 1000, got 5000"),
        ("sensors: {accel_noise: .nan}", "s.yaml: sensors.accel_noise:"),
        ("sensors: {gps_rate_hz: 0}", "s.yaml: sensors.gps_rate_hz: must be >= 0.1"),
    ],
)
def test_each_bad_sensors_value_is_named(tmp_path, text, words):
    from simulator.scenario import ScenarioError

    with pytest.raises(ScenarioError) as err:
        _load(tmp_path, text)
    assert words in str(err.value)


def test_sitl_sim_sensor_options():
    from simulator.__main__ import build_parser, main

    p = build_parser()
    assert (p.parse_args([]).sensors, p.parse_args([]).seed, p.parse_args(["--imu-noise"]).imu_noise) == (
        None,
        None,
        True,
    )
    assert "alias of --sensors realistic" in " ".join(p.format_help().split())
    with pytest.raises(SystemExit) as exit_:
        main(["--imu-noise", "--sensors", "ideal"])
    assert exit_.value.code == 2
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        assert main(["--seed", "-1", "--port", "1"]) == 2  # SIM_SENS_SEED's range, said before binding
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def test_a_new_seed_reseeds_and_keeps_the_failures():
    store = dict(REALISTIC, SIM_SENS_SEED=1)
    s = SensorSuite(store, PHYSICS_HZ, 4, DEFAULT_HOME)
    assert s.inject(F.UNIT_BARO, F.STUCK, 1) is None
    run(s, 0.5)
    store["SIM_SENS_SEED"] = 2
    s.configure(store)
    fresh_seed = SensorSuite(dict(REALISTIC, SIM_SENS_SEED=2), PHYSICS_HZ, 4, DEFAULT_HOME)
    a, b = run(s, 1.0, 0.5, fixed=STILL), run(fresh_seed, 1.0, 0.5, fixed=STILL)
    assert s.active_failures() == [(F.UNIT_BARO, F.STUCK, 1)]
    assert [r[4] for r in a if r[1] & FIELDS_MAG] == [r[4] for r in b if r[1] & FIELDS_MAG]  # the compass: seed 2's
