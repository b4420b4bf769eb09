"""Wind disturbances: Dryden turbulence (seeded) and 1-cosine gusts. Pure: no clocks, no I/O.

Dryden (MIL-F-8785C / MIL-HDBK-1797), one intensity sigma [m/s] and one length scale L [m] for
all three axes (the isotropic form; the standard's low-altitude rules give L_u = L_v != L_w and
sigma_u = sigma_v != sigma_w, which a scenario can approximate by its choice of L and sigma).
With a = V / L (V the airspeed that convects the frozen turbulence past the vehicle [m/s]):

- longitudinal u: H_u(s) = sigma sqrt(2 L / (pi V)) / (1 + s / a): a first-order Gauss-Markov
  process, autocorrelation sigma^2 exp(-a tau);
- lateral v and vertical w: H_v(s) = sigma sqrt(L / (pi V)) (1 + sqrt(3) s / a) / (1 + s / a)^2,
  autocorrelation sigma^2 (1 - a tau / 2) exp(-a tau).

Both are discretised exactly for the hold interval h (zero-order hold of white noise is not
needed: the discrete transition and the covariance of the noise it accumulates are the
integrals of the continuous filters): u_{k+1} = e u_k + sqrt(1 - e^2) n with e = exp(-a h); the
second-order filter as two cascaded first-order states y1' = a (n - y1), y2' = a (y1 - y2),
output sqrt(3) y1 + (1 - sqrt(3)) y2 (the partial fractions of H_v), with transition
exp(-a h) [[1, 0], [a h, 1]] and noise covariance [[g1 / 2, g2 / 4], [g2 / 4, g3 / 8]] where
g_k = lower incomplete gamma(k, 2 a h) (white-noise intensity chosen so the output variance is
exactly 1). The states are kept at unit variance and scaled by sigma at the output, so a new
sigma applies at once; they start from their stationary distribution, so the statistics hold
from t = 0. V varies with the flight; a hovering vehicle (V -> 0) would freeze the turbulence,
so V is floored at :data:`MIN_CONVECTION_M_S` (eddies evolve even in still air).

Axes: u along the horizontal mean wind (north when there is none), v to its right
(horizontal), w down; :meth:`Dryden.step` returns NED.

Gusts: the 1-cosine gust of MIL-F-8785C, v(t) = A / 2 (1 - cos(2 pi (t - t0) / D)) for
t0 <= t <= t0 + D (A an NED vector [m/s], D the duration [s]), zero outside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MIN_CONVECTION_M_S = 1.0  # floor of V: at hover L / V would be infinite
_SQRT3 = math.sqrt(3.0)


def lower_gamma(k: int, x: float) -> float:
    """The lower incomplete gamma function gamma(k, x) for k = 1, 2, 3 and x >= 0, without the
    cancellation of its closed form at small x (series below 0.5)."""
    if x < 0.5:
        # gamma(k, x) = x^k sum_n (-x)^n / (n! (k + n))
        total, term = 0.0, 1.0
        for n in range(30):
            total += term / (k + n)
            term *= -x / (n + 1)
        return x**k * total
    e = math.exp(-x)
    if k == 1:
        return 1.0 - e
    if k == 2:
        return 1.0 - e * (1.0 + x)
    return 2.0 - e * (x * x + 2.0 * x + 2.0)


def second_order_step(a_h: float) -> tuple[tuple, tuple]:
    """Transition (p11, p21, p22) and the Cholesky factor (l11, l21, l22) of the noise of the
    Dryden v/w filter's two unit-variance states over one interval with a h = ``a_h``."""
    e = math.exp(-a_h)
    x = 2.0 * a_h
    q11, q21, q22 = lower_gamma(1, x) / 2.0, lower_gamma(2, x) / 4.0, lower_gamma(3, x) / 8.0
    l11 = math.sqrt(max(q11, 0.0))
    l21 = q21 / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
    return (e, a_h * e, e), (l11, l21, l22)


class Dryden:
    """Three Dryden components over NED, advanced one hold interval at a time.

    Args:
        seed: the generator's seed (``numpy.random.default_rng``); the same seed and the same
            sequence of :meth:`step` calls give the same numbers.
    """

    def __init__(self, seed: int = 0):
        self.reseed(seed)

    def reseed(self, seed: int) -> None:
        """Restart the noise from ``seed`` and draw the states from their stationary law."""
        self._rng = np.random.default_rng(int(seed))
        n = self._rng.standard_normal(5)
        self._u = float(n[0])
        # stationary covariance of (y1, y2): [[1/2, 1/4], [1/4, 1/4]]
        r, c = math.sqrt(0.5), math.sqrt(0.125)  # its Cholesky factor [[r, 0], [r / 2, c]]
        self._lat = [r * n[1], r / 2.0 * n[1] + c * n[2]]
        self._ver = [r * n[3], r / 2.0 * n[3] + c * n[4]]

    @staticmethod
    def _advance(y: list, phi: tuple, chol: tuple, n1: float, n2: float) -> float:
        p11, p21, p22 = phi
        l11, l21, l22 = chol
        y1, y2 = y
        y[0] = p11 * y1 + l11 * n1
        y[1] = p21 * y1 + p22 * y2 + l21 * n1 + l22 * n2
        return _SQRT3 * y[0] + (1.0 - _SQRT3) * y[1]

    def step_axes(self, h_s: float, airspeed_m_s: float, length_m: float) -> tuple[float, float, float]:
        """Advance by ``h_s`` [s]; the unit-variance (u, v, w) at its end (wind axes)."""
        v = max(float(airspeed_m_s), MIN_CONVECTION_M_S)
        a_h = v * float(h_s) / float(length_m)
        n = self._rng.standard_normal(5)
        e = math.exp(-a_h)
        self._u = e * self._u + math.sqrt(max(1.0 - e * e, 0.0)) * n[0]
        phi, chol = second_order_step(a_h)
        lat = self._advance(self._lat, phi, chol, n[1], n[2])
        ver = self._advance(self._ver, phi, chol, n[3], n[4])
        return self._u, lat, ver

    def step(self, h_s: float, airspeed_m_s: float, sigma_m_s: float, length_m: float, mean_wind_ned) -> tuple:
        """Advance by ``h_s`` [s]; the turbulence velocity, NED [m/s], at its end."""
        u, lat, ver = self.step_axes(h_s, airspeed_m_s, length_m)
        wn, we = float(mean_wind_ned[0]), float(mean_wind_ned[1])
        norm = math.hypot(wn, we)
        cn, ce = (wn / norm, we / norm) if norm > 1e-9 else (1.0, 0.0)
        s = float(sigma_m_s)
        # v axis: the horizontal right of u (NED: right of north is east)
        return s * (cn * u - ce * lat), s * (ce * u + cn * lat), s * ver


@dataclass(frozen=True)
class Gust:
    """A 1-cosine gust: starts at t0_s [s], lasts duration_s [s], peak amplitude NED [m/s]."""

    t0_s: float
    duration_s: float
    amplitude_ned_m_s: tuple[float, float, float]

    def velocity(self, t_s: float) -> tuple[float, float, float] | None:
        """The gust's velocity NED [m/s] at t_s, None outside [t0, t0 + D]."""
        tau = t_s - self.t0_s
        if tau < 0.0 or tau > self.duration_s:
            return None
        k = 0.5 * (1.0 - math.cos(2.0 * math.pi * tau / self.duration_s))
        a = self.amplitude_ned_m_s
        return k * a[0], k * a[1], k * a[2]

    def over(self, t_s: float) -> bool:
        return t_s > self.t0_s + self.duration_s
