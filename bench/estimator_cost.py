"""CPU cost of one HIL exchange on the autopilot's receive side (HilDecoder + Autopilot.hil_sensor,
disarmed, so no control law), with EST_TYPE 0 (truth) and EST_TYPE 1 (the EKF: IMU propagation
every exchange, baro + mag + tilt at 50 Hz, GPS at 10 Hz). Not part of ``make bench``:

    .venv/bin/python bench/estimator_cost.py

Process CPU time (not wall time: the numbers hold on a loaded machine), mean per exchange.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.core import Autopilot  # noqa: E402
from autopilot.mavlink.hil import HilDecoder  # noqa: E402
from autopilot.param_table import make_param_store  # noqa: E402
from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane  # noqa: E402
from sitl_common.hil_codec import codecs  # noqa: E402
from sitl_common.vehicle_config import load_vehicle  # noqa: E402

C = codecs(1, 25)
COV = [math.nan] + [0.0] * 20
LTP = LocalTangentPlane.at(DEFAULT_HOME)


def exchanges(n: int, seed: int = 0) -> list:
    """n exchanges at 250 Hz of a vehicle at rest 1 m up: ODOMETRY, HIL_SENSOR (noisy), HIL_GPS."""
    rng = np.random.default_rng(seed)
    lat, lon, alt = LTP.to_geodetic(0.0, 0.0, -1.0)
    out = []
    for k in range(n):
        t = k * 4000
        odom = C["ODOMETRY"].unpack(C["ODOMETRY"].pack(0, t, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                                       0.0, 0.0, 0.0, *COV, *COV, 1, 1, 0, 0, 100))  # fmt: skip
        w = 0.01 * rng.standard_normal(10)
        sensor = C["HIL_SENSOR"].unpack(C["HIL_SENSOR"].pack(1, t, w[0], w[1], -9.81 + w[2], w[3], w[4], w[5],
                                                             0.21, 0.0, 0.42, 1013.0, 0.0, 489.0 + w[9], 15.0,
                                                             0x1FFF, 0))  # fmt: skip
        gps = None
        if k % 25 == 0:
            gps = mavlink2.MAVLink_hil_gps_message(t, 3, int(lat * 1e7), int(lon * 1e7), int(alt * 1000), 30, 50,
                                                   0, 0, 0, 0, 0, 10, 0, 0)  # fmt: skip
        out.append((odom, sensor, gps))
    return out


def cost_us(est_type: int, n: int = 6000, warm: int = 500) -> float:
    ap = Autopilot(load_vehicle(), make_param_store({"EST_TYPE": est_type}), rate_hz=250.0, home_alt_amsl_m=488.0)
    ap.commander.set_sim_link(True)
    dec = HilDecoder()
    data = exchanges(n + warm)

    def run(batch):
        for odom, sensor, gps in batch:
            dec.odometry(odom)
            if gps is not None:
                dec.gps(gps)
            t, st, acc = dec.sensor(sensor)
            ap.hil_sensor(t, st, 0.0, acc, dec)

    run(data[:warm])
    t0 = time.process_time()
    run(data[warm:])
    return (time.process_time() - t0) / n * 1e6


if __name__ == "__main__":
    for est in (0, 1, 0, 1):
        print(f"EST_TYPE {est}: {cost_us(est):6.1f} us CPU per exchange")
