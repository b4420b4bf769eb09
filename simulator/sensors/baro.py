"""The barometer: the ISA troposphere at the measured altitude, with white noise and a linear
drift in altitude. Pure; the noise from the caller's numpy ``Generator``.

A reading is (abs_pressure [hPa], pressure altitude [m AMSL], temperature [degC]): the pressure
is that of the ISA at h + drift * t + n (h the true altitude AMSL), the pressure altitude that
same h + drift * t + n, the temperature the ISA's at h (no noise).
"""

from __future__ import annotations

BARO_WRONG_OFFSET_M = 10.0  # FAILURE_TYPE_WRONG: reads 10 m high
GARBAGE_ALT_RANGE_M = (-500.0, 9000.0)  # garbage: a uniform altitude in the troposphere


def isa_pressure_hpa(alt_m: float) -> float:
    """ISA troposphere static pressure [hPa] at altitude alt_m [m] AMSL."""
    return 1013.25 * max(1.0 - 2.25577e-5 * alt_m, 1e-6) ** 5.25588


def isa_temperature_c(alt_m: float) -> float:
    return 15.0 - 0.0065 * alt_m


class Barometer:
    def __init__(self):
        self.noise_m = self.drift_m_s = 0.0

    def configure(self, noise_m: float, drift_m_s: float) -> None:
        self.noise_m, self.drift_m_s = float(noise_m), float(drift_m_s)

    def measure(self, truth, dt_s: float, rng) -> tuple:
        """``truth`` = (true altitude AMSL [m], t [s])."""
        alt, t_s = truth
        h = alt
        if self.drift_m_s != 0.0:
            h += self.drift_m_s * t_s
        if self.noise_m != 0.0:
            h += self.noise_m * float(rng.standard_normal())
        return (isa_pressure_hpa(h), h, isa_temperature_c(alt))

    @staticmethod
    def garbage(rng) -> tuple:
        h = float(rng.uniform(*GARBAGE_ALT_RANGE_M))
        return (isa_pressure_hpa(h), h, isa_temperature_c(h))

    @staticmethod
    def wrong(value) -> tuple:
        h = value[1] + BARO_WRONG_OFFSET_M
        return (isa_pressure_hpa(h), h, value[2])
