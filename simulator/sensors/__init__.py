"""The simulator's sensors (pure: no sockets, no clocks; seeded numpy Generators): IMU, compass,
barometer and GPS models, their rates, latency and failures (:mod:`suite`), and their SIM_*
parameters (:mod:`params`)."""

from simulator.sensors.gps import GpsFix, GpsReading
from simulator.sensors.params import PRESETS, SCENARIO_KEYS, SENSOR_PARAM_NAMES, SENSOR_PARAMS
from simulator.sensors.suite import SensorSuite

__all__ = ["GpsFix", "GpsReading", "PRESETS", "SCENARIO_KEYS", "SENSOR_PARAM_NAMES", "SENSOR_PARAMS", "SensorSuite"]
