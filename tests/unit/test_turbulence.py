"""Dryden turbulence and 1-cosine gusts (simulator/physics/turbulence.py), physical criteria:
each component's standard deviation within 10 % of the intensity, the autocorrelations of the
Dryden forms at one and two correlation lengths (longitudinal exp(-1); lateral/vertical
(1 - 1/2) exp(-1) at L and a zero crossing at 2 L), the same numbers from the same seed, and the
gust's 1-cosine shape. Then in a session: zero turbulence leaves the wind exactly the constant
one, a turbulent hover's wind (what the drag sees) has the intensity asked for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator.physics.turbulence import Dryden, Gust, lower_gamma, second_order_step
from simulator.session import create_session
from sitl_common.vehicle_config import load_vehicle

pytestmark = pytest.mark.unit

H, V, L = 0.02, 10.0, 10.0  # step [s], convection speed [m/s], length scale [m]: L / V = 1 s


def _series(seed: int, n: int) -> np.ndarray:
    d = Dryden(seed)
    return np.array([d.step_axes(H, V, L) for _ in range(n)])


def _autocorr(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float((x[:-lag] * x[lag:]).mean() / x.var())


@pytest.fixture(scope="module")
def series() -> np.ndarray:
    return _series(7, 40000)  # 800 correlation times


def test_standard_deviation_is_the_intensity(series):
    for sigma in (0.5, 2.0):
        std = (sigma * series).std(axis=0)
        assert np.all(np.abs(std / sigma - 1.0) < 0.10), std


def test_correlation_length_is_the_length_scale(series):
    k = int(round(L / V / H))  # one length scale of travel
    u, v, w = series.T
    assert abs(_autocorr(u, k) - math.exp(-1.0)) < 0.05  # R_u(L) = exp(-1)
    for c in (v, w):
        assert abs(_autocorr(c, k) - 0.5 * math.exp(-1.0)) < 0.05  # R_v(L) = (1 - 1/2) exp(-1)
        assert abs(_autocorr(c, 2 * k)) < 0.05  # R_v(2 L) = 0
    # the integral length scale of u (R_u integrated over lags up to 3 L, times V) is L (1 - e^-3)
    lags = np.arange(1, 3 * k)
    integral = H * V * (0.5 + sum(_autocorr(u, int(j)) for j in lags) + 0.5 * _autocorr(u, 3 * k))
    assert abs(integral / (L * (1.0 - math.exp(-3.0))) - 1.0) < 0.15, integral


def test_same_seed_same_numbers_other_seed_others():
    a, b, c = _series(3, 500), _series(3, 500), _series(4, 500)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_incomplete_gamma_series_meets_the_closed_form():
    for k in (1, 2, 3):
        for x in (0.3, 0.49):
            closed = {1: 1 - math.exp(-x), 2: 1 - math.exp(-x) * (1 + x), 3: 2 - math.exp(-x) * (x * x + 2 * x + 2)}[k]
            assert lower_gamma(k, x) == pytest.approx(closed, rel=1e-12)
    (p11, p21, p22), (l11, l21, l22) = second_order_step(50.0)  # long step: the stationary law
    assert p11 < 1e-20 and l11**2 == pytest.approx(0.5) and l21 * l11 == pytest.approx(0.25)


def test_ned_axes_follow_the_mean_wind():
    d1, d2 = Dryden(5), Dryden(5)
    north = d1.step(H, V, 1.0, L, (3.0, 0.0, 0.0))
    east = d2.step(H, V, 1.0, L, (0.0, 3.0, 0.0))
    # u along the mean wind: the same draw, rotated by 90 degrees (north -> east, east -> -north)
    assert east[0] == pytest.approx(-north[1]) and east[1] == pytest.approx(north[0]) and east[2] == north[2]


def test_one_minus_cosine_gust():
    g = Gust(2.0, 1.0, (4.0, 0.0, -2.0))
    assert g.velocity(1.99) is None and g.velocity(3.01) is None
    assert g.velocity(2.5) == pytest.approx((4.0, 0.0, -2.0))  # peak at mid-duration
    assert g.velocity(2.25) == pytest.approx((2.0, 0.0, -1.0))
    assert g.velocity(2.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def _hover_session(**turb):
    vehicle = load_vehicle()
    s = create_session(vehicle, None, rate_hz=250.0, physics_rate_hz=1000.0)
    for name, value in turb.items():
        s.set_param(name, value)
    return s


def test_zero_turbulence_keeps_the_constant_wind_exactly():
    s = _hover_session(SIM_WIND_N=2.0)
    for _ in range(50):
        s.advance()
    assert s.plant.wind_ned_m_s.tolist() == [2.0, 0.0, 0.0] and not s.disturbances.active


def test_turbulent_wind_in_a_session_has_the_intensity():
    s = _hover_session(SIM_WIND_TURB=1.5, SIM_WIND_TURB_L=0.5, SIM_WIND_N=4.0, SIM_WIND_SEED=9)
    winds = []
    for _ in range(10000):  # 40 s, landed: convection at the 4 m/s mean wind, L / V = 0.125 s
        s.advance()
        winds.append(s.plant.wind_ned_m_s.copy())
    w = np.array(winds)
    assert abs(w[:, 0].mean() - 4.0) < 0.3  # the mean wind stays (the mean of 320 correlation times: +-0.08)
    assert np.all(np.abs(w.std(axis=0) / 1.5 - 1.0) < 0.15), w.std(axis=0)
    s.set_param("SIM_WIND_TURB", 0.0)
    s.advance()
    assert s.plant.wind_ned_m_s.tolist() == [4.0, 0.0, 0.0]  # off again: the constant wind exactly
