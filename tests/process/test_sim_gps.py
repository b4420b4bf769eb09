"""HIL_GPS on the wire: a real ``sitl-sim`` sends it at 10 Hz of simulated time in PX4's units,
inside the exchange's datagram (ODOMETRY, HIL_GPS, HIL_SENSOR), without changing the lockstep
exchange; SIM_GPS_ENABLE stops it; the autopilot's HIL receive path skips it harmlessly."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2
from test_autopilot_hil_fastpath import _Rig
from test_sim_process import AIRBORNE, STATE_IDS, FakeAutopilot, peers, sim  # noqa: F401 (fixtures)

import simulator.hil_values as hv
from simulator.sensors.gps import GpsReading
from sitl_common.geodesy import DEFAULT_HOME
from sitl_common.hil_codec import codecs

GPS_ID = mavlink2.MAVLINK_MSG_ID_HIL_GPS


def test_sitl_sim_sends_hil_gps_at_10_hz_in_px4_units(sim, peers):  # noqa: F811 (the imported fixtures)
    port, _ = sim(scenario_text=AIRBORNE.format(events="[]"))
    ap = peers(FakeAutopilot, port)
    odom, _ = ap.connect()
    seen = []
    odom = ap.step_to(odom, 1_000_000, on_message=seen.append)
    gps = [m for m in seen if m.get_msgId() == GPS_ID]
    # 10 Hz of simulated time, on the 100 ms grid (t = 0 came with the connect)
    assert [m.time_usec for m in gps] == [100_000 * k for k in range(1, 10)]
    for m in gps:  # between the ODOMETRY and the HIL_SENSOR of its own exchange
        i = next(k for k, x in enumerate(seen) if x is m)
        assert seen[i - 1].get_msgId() == STATE_IDS[0] and seen[i - 1].time_usec == m.time_usec
        assert seen[i + 1].get_msgId() == STATE_IDS[1] and seen[i + 1].time_usec == m.time_usec
    sensors = sorted({m.time_usec for m in seen if m.get_msgId() == STATE_IDS[1]})
    assert sensors == list(range(4000, 1_000_000, 4000))  # one exchange every 4 ms, as before (0: connect)
    # PX4's units: degE7, mm AMSL, cm, cm/s, cdeg; hovering 1 m above home
    lat, lon, alt = DEFAULT_HOME
    for m in gps:
        assert (m.lat, m.lon) == (round(lat * 1e7), round(lon * 1e7))
        assert m.alt == pytest.approx((alt + 1.0) * 1000.0, abs=1)
        assert (m.fix_type, m.satellites_visible, m.eph, m.epv, m.id, m.yaw) == (3, 10, 1, 1, 0, 0)
        assert abs(m.vn) <= 1 and abs(m.ve) <= 1 and abs(m.vd) <= 1 and m.vel <= 1 and 0 <= m.cog < 36000
    # SIM_GPS_ENABLE = 0: no more HIL_GPS, the exchange goes on
    ap.send(mavlink2.MAVLink_param_set_message(1, 25, b"SIM_GPS_ENABLE", 0.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    later = []
    odom = ap.step_to(odom, 1_500_000, on_message=later.append)
    echo = [m for m in later if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_PARAM_VALUE]
    assert echo and echo[0].param_value == 0.0
    t_off = min(m.time_usec for m in later if m.get_msgId() == STATE_IDS[0])
    assert not [m for m in later if m.get_msgId() == GPS_ID and m.time_usec > t_off + 4000]


def test_the_autopilot_skips_hil_gps_harmlessly():
    """ODOMETRY + HIL_GPS + HIL_SENSOR in one datagram: one state, nothing dropped, no stranger,
    nothing forwarded to the ground (until the estimator of issue 11 reads it)."""
    rig = _Rig()
    try:
        odom, sensor = rig.state_frames(100_000, (1.0, 2.0, -3.0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, -9.8))
        fix = GpsReading(47.4, 8.5, 491.0, 1.0, 0.0, 0.0, 0.5, 1.0, 3, 10)
        gps = codecs(1, 25)["HIL_GPS"].pack(1, *hv.gps_values(100_000, fix))
        rig.send(odom + gps + sensor)
        ((t, state, _),) = rig.read()
        assert t == 100_000 and np.allclose(state.position_ned_m, (1.0, 2.0, -3.0))
        stats = rig.node.stats
        assert (stats["dropped"], stats["sim_strangers"], stats["hil_sensor"]) == (0, 0, 1)
        assert rig.node.router.forwarded == 0
    finally:
        rig.close()
