"""Detecting a lost rotor from the data alone: the wrench the rotors should have made against the
one the motion shows (issue 20). Pure code.

Every control period the detector compares, over the period just flown,

- expected: the collective thrust and roll/pitch torque of eq. (7) at the rotor speeds the
  previous command drove (a first-order lag of FT_DET_TAU towards it, <w^2> over the period);
- measured: ``f = m (g e3 - a) . R e3`` and ``tau = J alpha + omega x J omega``, with a and alpha
  the finite differences of the state's velocity and angular velocity.

The expected wrench is computed twice, with the lag and without it (instant rotors): a rotor
is judged lost only when both see it, so a lag the detector assumes wrong (a rotor slower or
faster than FT_DET_TAU) cannot fake a loss when its command drops. All three wrenches may be
low-passed alike (FT_DET_FILT; 0, the default, on the truth: a lost rotor is 10 N, far above
any model error, and every control period of delay costs attitude the law cannot win back). The residual
``D = (f_meas - f_exp, (tau_x_meas - tau_x_exp) / d, (tau_y_meas - tau_y_exp) / d)`` [N] is what a
single rotor's thrust change dT_k would make: ``D = b_k dT_k``, b_k = (1, -y_k / d, x_k / d) (the
'+' frame: (1, 0, 1), (1, -1, 0), (1, 0, -1), (1, 1, 0)). For each rotor the least-squares dT_k and
what it leaves unexplained are computed; rotor k is lost when it explains the residual (the rest
below FT_DET_FIT of |b_k dT_k|) and ``-dT_k`` lies between (1 - FT_DET_EFF) and (2 - FT_DET_EFF)
times the thrust expected of it, for FT_DET_TIME in a row. The yaw torque is not used: its lever
c_M / c_T = 8 mm is 40 times shorter than the arm, so drag torques nobody models (rotational
damping) would dominate it.

A weak rotor (60 %: dT = -0.4 T) or a centre-of-mass offset (a torque without the thrust change)
is not a lost rotor; the no-false-detection tests fly every scenario of config/scenarios.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from autopilot.laws.model import VehicleModel
from sitl_common.params import ParamSpec, read_param

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("FT_DET_EFF", 0.3, 0.0, 0.9, "", "Rotor-loss detection: a rotor below this share of its thrust is lost."),
    ParamSpec("FT_DET_FIT", 0.5, 0.05, 1.0, "", "Rotor-loss detection: residual share a single rotor must explain."),
    ParamSpec("FT_DET_TIME", 0.008, 0.0, 1.0, "s", "Rotor-loss detection: how long the evidence must last."),
    ParamSpec("FT_DET_TAU", 0.03, 0.0, 0.5, "s", "Rotor-loss detection: rotor lag time constant it assumes."),
    ParamSpec("FT_DET_FILT", 0.0, 0.0, 0.5, "s", "Rotor-loss detection: low-pass time constant of the wrenches."),
    ParamSpec(
        "FT_DET_MIN_T", 3.0, 0.0, 100.0, "N", "Rotor-loss detection: only a rotor expected to push this much is judged."
    ),
)
_SPECS = {s.name: s for s in PARAMS}
# Judged only while the body z axis is within 60 deg of down (cos 60 deg; PX4's FD_FAIL_R/P default
# and this project's FD_FAIL_TILT): a tumbling vehicle is the flip detector's, and the relaxed-hover
# law cannot take it over from there.
MIN_UPRIGHT = 0.5


class RotorFailureDetector:
    """``update(state, commanded_speeds_rad_s)`` once per control period (the command that was
    flown over the period ending at ``state``); returns the lost rotor (1-based) or None."""

    def __init__(self, model: VehicleModel, params: Mapping[str, float], dt_s: float):
        self.model = model
        self.dt_s = float(dt_s)
        p = {name: float(read_param(spec, params)) for name, spec in _SPECS.items()}
        self.efficiency = p["FT_DET_EFF"]
        self.fit = p["FT_DET_FIT"]
        self.persist_s = p["FT_DET_TIME"]
        self.min_thrust_n = p["FT_DET_MIN_T"]
        tau = p["FT_DET_TAU"]
        self._decay = math.exp(-self.dt_s / tau) if tau > 0.0 else 0.0
        self._decay_half = math.exp(-0.5 * self.dt_s / tau) if tau > 0.0 else 0.0
        filt = p["FT_DET_FILT"]
        self._alpha = 1.0 - math.exp(-self.dt_s / filt) if filt > 0.0 else 1.0
        af = model.airframe
        pos = af.motor_positions_frd_m()
        d = af.arm_length_m
        self._columns = np.stack([np.ones(af.n_motors), -pos[:, 1] / d, pos[:, 0] / d])  # (3, n) per newton
        self._c_t = af.thrust_coefficient
        self._arm = d
        self._J = np.array(model.inertia_kg_m2, dtype=float)
        self.reset()

    def reset(self) -> None:
        self._last = None  # (t, v, omega)
        self._speeds = None  # the rotor speeds the detector's lag model reached
        self._filtered = None  # low-passed (measured, expected lagged, expected instant), (3, 3)
        self._since = [None] * self.model.airframe.n_motors
        self.residual_n = np.zeros(3)
        self.thrust_change_n = np.zeros(self.model.airframe.n_motors)

    def _suspect(self, k: int, residual: np.ndarray, thrust_n: float) -> bool:
        """Rotor k explains ``residual`` (3,) [N] as a loss of more than (1 - FT_DET_EFF) of ``thrust_n``
        and not much more than it gave (a rotor cannot lose more than its thrust: a larger deficit is
        not one rotor, e.g. an estimate that stopped following the vehicle)."""
        b = self._columns[:, k]
        bb = float(b @ b)
        change = float(b @ residual) / bb
        self.thrust_change_n[k] = change
        unexplained = float(np.linalg.norm(residual - b * change))
        return (
            thrust_n >= self.min_thrust_n
            and (1.0 - self.efficiency) * thrust_n < -change < (2.0 - self.efficiency) * thrust_n
            and unexplained < self.fit * abs(change) * math.sqrt(bb)
        )

    def update(self, state, commanded_speeds_rad_s) -> int | None:
        last = self._last
        if last is not None and np.array_equal(state.omega_frd_rad_s, last[2]):
            # the same angular velocity twice: a state that did not move (an estimate held over
            # a gap) says nothing about this period; start again from the next one
            self.reset()
            return None
        self._last = (state.t_s, state.velocity_ned_m_s.copy(), state.omega_frd_rad_s.copy())
        if commanded_speeds_rad_s is None:
            self._speeds = None
            return None
        c = np.asarray(commanded_speeds_rad_s, dtype=float)
        w0 = c if self._speeds is None else self._speeds
        w_half = c + (w0 - c) * self._decay_half
        w1 = c + (w0 - c) * self._decay
        self._speeds = w1
        if last is None or not state.t_s > last[0]:
            return None
        h = state.t_s - last[0]
        lagged = self._c_t * (w0 * w0 + 4.0 * w_half * w_half + w1 * w1) / 6.0  # Simpson's <T_i>
        instant = self._c_t * c * c  # rotors without lag: the other bound on what they pushed
        g = self.model.gravity_m_s2
        accel = (state.velocity_ned_m_s - last[1]) / h
        alpha = (state.omega_frd_rad_s - last[2]) / h
        omega = 0.5 * (state.omega_frd_rad_s + last[2])
        torque = self._J @ alpha + np.cross(omega, self._J @ omega)
        f_meas = self.model.mass_kg * float((np.array([0.0, 0.0, g]) - accel) @ state.R[:, 2])
        measured = np.array([f_meas, torque[0] / self._arm, torque[1] / self._arm])
        values = np.stack([measured, self._columns @ lagged, self._columns @ instant])
        self._filtered = values if self._filtered is None else self._filtered + self._alpha * (values - self._filtered)
        meas, exp_lag, exp_inst = self._filtered
        self.residual_n = meas - exp_lag
        lost = None
        if state.R[2, 2] < MIN_UPRIGHT:  # tumbling: nothing the override could save, nothing judged
            self._since = [None] * len(self._since)
            return None
        for k in range(self._columns.shape[1]):
            # a loss only if both rotor models (lagged and instant) see it: a lag the detector
            # assumes wrong cannot make one
            if not (self._suspect(k, meas - exp_lag, lagged[k]) and self._suspect(k, meas - exp_inst, instant[k])):
                self._since[k] = None
                continue
            if self._since[k] is None:
                self._since[k] = last[0]
            if state.t_s - self._since[k] >= self.persist_s - 1e-9 and lost is None:
                lost = k + 1
        return lost
