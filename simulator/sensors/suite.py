"""All the simulator's sensors together: what HIL_SENSOR and HIL_GPS carry at each exchange.

Pure: no sockets, no clocks; seeded numpy Generators (``SIM_SENS_SEED``; each sensor has its
own noise stream and failure stream, so a setting of one sensor never changes another's noise).
:class:`SensorSuite` is configured from the SIM_* parameters (:mod:`simulator.sensors.params`)
and sampled once per physics step index (a second call at the same step returns the same
readings, so extra ``measure()`` calls change nothing):

- IMU (gyroscope, accelerometer) at every exchange, body FRD;
- magnetometer at ``SIM_MAG_RATE``, barometer at ``SIM_BARO_RATE`` (held between samples; the
  fields_updated bits say which are fresh);
- GPS at ``SIM_GPS_RATE`` while ``SIM_GPS_ENABLE``, ``SIM_GPS_LAG_MS`` behind the truth.

Failures: :meth:`SensorSuite.inject` (PX4's MAV_CMD_INJECT_FAILURE codes,
:mod:`simulator.sensors.failures`), :meth:`SensorSuite.active_failures`. A change (parameter or
failure) takes effect from the next sample.
"""

from __future__ import annotations

import numpy as np

from simulator.sensors import failures as F
from simulator.sensors.baro import Barometer, isa_pressure_hpa, isa_temperature_c
from simulator.sensors.channel import Channel
from simulator.sensors.gps import GpsReading, GpsReceiver, geodetic
from simulator.sensors.imu import accelerometer, gyroscope
from simulator.sensors.mag import Magnetometer
from sitl_common.geodesy import LocalTangentPlane

# HIL_SENSOR.fields_updated (MAVLink HIL_SENSOR_UPDATED_FLAGS), as sitl_common.hil's
# SENSOR_FIELDS_* (that module imports pymavlink, which this pure package may not); no airspeed
# sensor, so the differential pressure bit (10) is never set.
FIELDS_ACCEL = 0x007
FIELDS_GYRO = 0x038
FIELDS_MAG = 0x1C0
FIELDS_BARO = 0x200 | 0x800 | 0x1000  # abs pressure, pressure altitude, temperature
FIELDS_FRESH_ALL = FIELDS_ACCEL | FIELDS_GYRO | FIELDS_MAG | FIELDS_BARO


class SensorSuite:
    """Args:
        params: a Mapping with the SENSOR_PARAMS names (the session's ParamStore).
        physics_rate_hz: steps per second of the step index.
        steps_per_exchange: physics steps per exchange (the IMU's period).
        home: (lat [deg], lon [deg], alt AMSL [m]) of the NED origin (the compass's field).

    After :meth:`sample`: ``accel``, ``gyro`` (3 floats, FRD, m/s^2 and rad/s), ``mag`` (gauss),
    ``baro`` (pressure [hPa], pressure altitude [m], temperature [degC]), ``fields_updated`` and
    ``gps`` (a :class:`~simulator.sensors.gps.GpsReading` when a fix is due, else None).
    """

    def __init__(self, params, physics_rate_hz: float, steps_per_exchange: int, home):
        self.physics_rate_hz = float(physics_rate_hz)
        self.steps_per_exchange = int(steps_per_exchange)
        self._ltp = LocalTangentPlane.at(home)
        alt0 = float(home[2])
        self._initial = {
            F.UNIT_GYRO: (0.0, 0.0, 0.0),
            F.UNIT_ACCEL: (0.0, 0.0, 0.0),
            F.UNIT_MAG: (0.0, 0.0, 0.0),
            F.UNIT_BARO: (isa_pressure_hpa(alt0), alt0, isa_temperature_c(alt0)),
            F.UNIT_GPS: None,
        }
        self._gyro, self._accel, self._mag = gyroscope(), accelerometer(), Magnetometer(home)
        self._baro, self._gps = Barometer(), GpsReceiver()
        self._models = {
            F.UNIT_GYRO: self._gyro,
            F.UNIT_ACCEL: self._accel,
            F.UNIT_MAG: self._mag,
            F.UNIT_BARO: self._baro,
            F.UNIT_GPS: self._gps,
        }
        self.seed: int | None = None
        self._step: int | None = None  # the step sampled last: sample() at the same step again changes nothing
        self.channels: dict[int, Channel] = {}
        self.configure(params)

    def _seed(self, seed: int) -> None:
        """New generators and channels (failures kept): each unit's noise and failure stream."""
        self.seed = int(seed)
        streams = np.random.SeedSequence(self.seed).spawn(2 * len(self._models))
        old = self.channels
        self.channels = {}
        for k, (unit, model) in enumerate(self._models.items()):
            gens = (np.random.default_rng(streams[2 * k]), np.random.default_rng(streams[2 * k + 1]))
            ch = Channel(unit, model, *gens, self.physics_rate_hz, self._initial[unit])
            if unit in old:
                ch.value, ch.next_step, ch.last_step = old[unit].value, old[unit].next_step, old[unit].last_step
                ch.failure = old[unit].failure
            self.channels[unit] = ch
        self.gyro_ch, self.accel_ch = self.channels[F.UNIT_GYRO], self.channels[F.UNIT_ACCEL]
        self.mag_ch, self.baro_ch, self.gps_ch = (self.channels[u] for u in (F.UNIT_MAG, F.UNIT_BARO, F.UNIT_GPS))

    def configure(self, params) -> None:
        """Read every SIM_* sensor parameter (called at start and after any of them changed)."""
        p = params
        if self.seed != int(p["SIM_SENS_SEED"]):
            self._seed(int(p["SIM_SENS_SEED"]))
        self._gyro.configure(p["SIM_GYR_NOISE"], p["SIM_GYR_BIAS_RW"], p["SIM_GYR_SCALE"])
        self._accel.configure(p["SIM_ACC_NOISE"], p["SIM_ACC_BIAS_RW"], p["SIM_ACC_SCALE"])
        self._mag.configure(p["SIM_MAG_NOISE"])
        self._baro.configure(p["SIM_BARO_NOISE"], p["SIM_BARO_DRIFT"])
        self._gps.configure(p["SIM_GPS_NOISE_H"], p["SIM_GPS_NOISE_V"], p["SIM_GPS_VNOISE"], p["SIM_GPS_NUMSATS"])
        spe = self.steps_per_exchange
        for ch in (self.gyro_ch, self.accel_ch):
            ch.set_rate(self.physics_rate_hz / spe, spe)
        self.mag_ch.set_rate(float(p["SIM_MAG_RATE"]), spe)
        self.baro_ch.set_rate(float(p["SIM_BARO_RATE"]), spe)
        self.gps_ch.set_rate(float(p["SIM_GPS_RATE"]), spe)
        self.gps_ch.set_lag(float(p["SIM_GPS_LAG_MS"]) * 1e-3)
        self.gps_enabled = bool(p["SIM_GPS_ENABLE"])
        self._refresh()

    def _refresh(self) -> None:
        # The IMU without noise, bias, scale, latency or failure is the truth itself: no model call.
        g, a = self.gyro_ch, self.accel_ch
        self._imu_plain = all(c.failure == F.OK and c.model.ideal and not c.delayed for c in (g, a))

    # --- failures ------------------------------------------------------------------------------
    def inject(self, unit: int, failure_type: int, instance: int) -> str | None:
        """Apply a failure as MAV_CMD_INJECT_FAILURE names it (param1..3): None when applied, else
        a short reason (not a sensor here, unknown type, instance > 1, not an integer)."""
        checked = F.check(unit, failure_type, instance)
        if isinstance(checked, str):
            return checked
        u, t = checked
        self.channels[u].set_failure(t)
        self._refresh()
        return None

    def active_failures(self) -> list[tuple[int, int, int]]:
        """(unit, type, instance) of each failure in force; instance is 1 (there is one of each)."""
        return [(u, ch.failure, 1) for u, ch in self.channels.items() if ch.failure != F.OK]

    # --- sampling ------------------------------------------------------------------------------
    def sample(self, step: int, t_s: float, specific_force_frd, omega_frd, q_wxyz, alt_amsl_m, pos_ned, vel_ned):
        """The readings at physics step ``step`` (time t_s [s]) of the truth given (FRD, NED, SI)."""
        if step == self._step:
            return
        self._step = step
        if self._imu_plain:
            self.accel = self.accel_ch.value = tuple(specific_force_frd)  # held for a later failure
            self.gyro = self.gyro_ch.value = tuple(omega_frd)
            bits = FIELDS_ACCEL | FIELDS_GYRO
        else:
            bits = 0
            if self.accel_ch.sample(step, specific_force_frd):
                bits |= FIELDS_ACCEL
            if self.gyro_ch.sample(step, omega_frd):
                bits |= FIELDS_GYRO
            self.accel, self.gyro = self.accel_ch.value, self.gyro_ch.value
        mag, baro, gps = self.mag_ch, self.baro_ch, self.gps_ch
        # due checks inline (attributes, not calls): most exchanges sample neither compass nor baro
        if (step >= mag.next_step or mag.delayed) and mag.sample(step, q_wxyz):
            bits |= FIELDS_MAG
        if (step >= baro.next_step or baro.delayed) and baro.sample(step, (alt_amsl_m, t_s)):
            bits |= FIELDS_BARO
        self.mag, self.baro = mag.value, baro.value
        fix = None
        if self.gps_enabled and (step >= gps.next_step or gps.delayed) and gps.sample(step, (*pos_ned, *vel_ned)):
            fix = geodetic(gps.value, self._ltp)
        self.gps: GpsReading | None = fix
        self.fields_updated = bits
