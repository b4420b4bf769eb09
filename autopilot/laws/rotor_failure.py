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
below FT_DET_FIT of |b_k dT_k|), ``-dT_k`` lies between (1 - FT_DET_EFF) and (2 - FT_DET_EFF)
times the thrust expected of it, and the thrust deficit alone and the torque alone each exceed
(1 - FT_DET_EFF) of it, for FT_DET_TIME in a row. The yaw torque is not used: its lever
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
from sitl_common.jit import njit
from sitl_common.params import ParamSpec, read_param

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("FT_DET_EFF", 0.2, 0.0, 0.9, "", "Rotor-loss detection: a rotor below this share of its thrust is lost."),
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


# memory layout of the kernel (one float64 array): what the detector remembers between periods
_M_HAVE_LAST, _M_T, _M_V, _M_W = 0, 1, 2, 5  # a previous state; its t [s], v NED (3), omega FRD (3)
_M_HAVE_SPEEDS, _M_HAVE_FILT, _M_FILT = 8, 9, 10  # lag model valid; filter valid; 9 filtered values
_M_RESIDUAL = 19  # residual of the lagged model (3) [N], for plots and tests
_M_SPEEDS = 22  # n: the rotor speeds the lag model reached; then n: since when suspect (nan: not)
# configuration array
_C_CT, _C_ARM, _C_MASS, _C_G, _C_DECAY, _C_DECAY_HALF, _C_ALPHA, _C_EFF, _C_FIT, _C_PERSIST, _C_MIN_T = range(11)
_C_J = 11  # J row major (9)


@njit
def _suspect(columns, k, r0, r1, r2, thrust_n, eff, fit, min_t):
    """Rotor k explains the residual (r0, r1, r2) [N] as a loss of more than (1 - eff) of
    ``thrust_n`` and not much more than it gave (a rotor cannot lose more than its thrust: a larger
    deficit is not one rotor, e.g. an estimate that stopped following the vehicle)."""
    b0, b1, b2 = columns[0, k], columns[1, k], columns[2, k]
    bb = b0 * b0 + b1 * b1 + b2 * b2
    change = (b0 * r0 + b1 * r1 + b2 * r2) / bb
    u0, u1, u2 = r0 - b0 * change, r1 - b1 * change, r2 - b2 * change
    unexplained = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    # and each part alone: the thrust deficit by itself, and the torque by itself, are the rotor's
    # (a weak rotor plus a torque from elsewhere, e.g. a centre-of-mass shift, can fit the sum)
    bt = b1 * b1 + b2 * b2
    torque_change = (b1 * r1 + b2 * r2) / bt
    low = (1.0 - eff) * thrust_n
    return (
        thrust_n >= min_t
        and low < -change < (2.0 - eff) * thrust_n
        and unexplained < fit * abs(change) * math.sqrt(bb)
        and -r0 / b0 > low
        and -torque_change > low
    )


@njit
def detector_step(mem, cfg, columns, t_s, v, w, r22, r02, r12, cmd, have_cmd):
    """One period (module docstring); returns the lost rotor (0-based) or -1. ``v``, ``w``: the
    state's velocity NED and angular velocity FRD; (r02, r12, r22): R e3; ``cmd``: the command
    flown over the period (``have_cmd`` 0: none)."""
    n = columns.shape[1]
    since = _M_SPEEDS + n
    if mem[_M_HAVE_LAST] != 0.0 and w[0] == mem[_M_W] and w[1] == mem[_M_W + 1] and w[2] == mem[_M_W + 2]:
        # the same angular velocity twice: a state that did not move (an estimate held over a
        # gap) says nothing about this period; start again from the next one
        mem[:] = 0.0
        for k in range(n):
            mem[since + k] = math.nan
        return -1
    had_last = mem[_M_HAVE_LAST] != 0.0
    t0 = mem[_M_T]
    h = t_s - t0
    v0x, v0y, v0z = mem[_M_V], mem[_M_V + 1], mem[_M_V + 2]
    w0x, w0y, w0z = mem[_M_W], mem[_M_W + 1], mem[_M_W + 2]
    mem[_M_HAVE_LAST] = 1.0
    mem[_M_T] = t_s
    for i in range(3):
        mem[_M_V + i] = v[i]
        mem[_M_W + i] = w[i]
    if have_cmd == 0:
        mem[_M_HAVE_SPEEDS] = 0.0
        return -1
    # the lag model over the period, and the two thrust bounds: <T_i> (Simpson) and c_T c^2
    ct = cfg[_C_CT]
    f_lag0 = 0.0
    f_lag1 = 0.0
    f_lag2 = 0.0
    f_ins0 = 0.0
    f_ins1 = 0.0
    f_ins2 = 0.0
    have_speeds = mem[_M_HAVE_SPEEDS] != 0.0
    lagged = np.empty(n)
    instant = np.empty(n)
    for k in range(n):
        c = cmd[k]
        s0 = mem[_M_SPEEDS + k] if have_speeds else c
        sh = c + (s0 - c) * cfg[_C_DECAY_HALF]
        s1 = c + (s0 - c) * cfg[_C_DECAY]
        mem[_M_SPEEDS + k] = s1
        lagged[k] = ct * (s0 * s0 + 4.0 * sh * sh + s1 * s1) / 6.0
        instant[k] = ct * c * c
        f_lag0 += columns[0, k] * lagged[k]
        f_lag1 += columns[1, k] * lagged[k]
        f_lag2 += columns[2, k] * lagged[k]
        f_ins0 += columns[0, k] * instant[k]
        f_ins1 += columns[1, k] * instant[k]
        f_ins2 += columns[2, k] * instant[k]
    mem[_M_HAVE_SPEEDS] = 1.0
    if not had_last or not h > 0.0:
        return -1
    # measured: f = m (g e3 - a) . R e3, tau = J alpha + omega x J omega (midpoint omega)
    ax, ay, az = (v[0] - v0x) / h, (v[1] - v0y) / h, (v[2] - v0z) / h
    f_meas = cfg[_C_MASS] * (-ax * r02 - ay * r12 + (cfg[_C_G] - az) * r22)
    alx, aly, alz = (w[0] - w0x) / h, (w[1] - w0y) / h, (w[2] - w0z) / h
    ox, oy, oz = 0.5 * (w[0] + w0x), 0.5 * (w[1] + w0y), 0.5 * (w[2] + w0z)
    j = _C_J
    hx = cfg[j + 0] * ox + cfg[j + 1] * oy + cfg[j + 2] * oz
    hy = cfg[j + 3] * ox + cfg[j + 4] * oy + cfg[j + 5] * oz
    hz = cfg[j + 6] * ox + cfg[j + 7] * oy + cfg[j + 8] * oz
    tx = cfg[j + 0] * alx + cfg[j + 1] * aly + cfg[j + 2] * alz + (oy * hz - oz * hy)
    ty = cfg[j + 3] * alx + cfg[j + 4] * aly + cfg[j + 5] * alz + (oz * hx - ox * hz)
    arm = cfg[_C_ARM]
    values = (f_meas, tx / arm, ty / arm, f_lag0, f_lag1, f_lag2, f_ins0, f_ins1, f_ins2)
    a = cfg[_C_ALPHA]
    for i in range(9):
        if mem[_M_HAVE_FILT] != 0.0:
            mem[_M_FILT + i] += a * (values[i] - mem[_M_FILT + i])
        else:
            mem[_M_FILT + i] = values[i]
    mem[_M_HAVE_FILT] = 1.0
    m0, m1, m2 = mem[_M_FILT], mem[_M_FILT + 1], mem[_M_FILT + 2]
    mem[_M_RESIDUAL] = m0 - mem[_M_FILT + 3]
    mem[_M_RESIDUAL + 1] = m1 - mem[_M_FILT + 4]
    mem[_M_RESIDUAL + 2] = m2 - mem[_M_FILT + 5]
    if r22 < MIN_UPRIGHT:  # tumbling: nothing the override could save, nothing judged
        for k in range(n):
            mem[since + k] = math.nan
        return -1
    lost = -1
    eff, fit, min_t = cfg[_C_EFF], cfg[_C_FIT], cfg[_C_MIN_T]
    for k in range(n):
        # a loss only if both rotor models (lagged and instant) see it: a lag the detector
        # assumes wrong cannot make one
        seen = _suspect(
            columns, k, m0 - mem[_M_FILT + 3], m1 - mem[_M_FILT + 4], m2 - mem[_M_FILT + 5], lagged[k], eff, fit, min_t
        ) and _suspect(
            columns, k, m0 - mem[_M_FILT + 6], m1 - mem[_M_FILT + 7], m2 - mem[_M_FILT + 8], instant[k], eff, fit, min_t
        )
        if not seen:
            mem[since + k] = math.nan
            continue
        if math.isnan(mem[since + k]):
            mem[since + k] = t0
        if t_s - mem[since + k] >= cfg[_C_PERSIST] - 1e-9 and lost < 0:
            lost = k
    return lost


class RotorFailureDetector:
    """``update(state, commanded_speeds_rad_s)`` once per control period (the command that was
    flown over the period ending at ``state``); returns the lost rotor (1-based) or None."""

    def __init__(self, model: VehicleModel, params: Mapping[str, float], dt_s: float):
        self.model = model
        self.dt_s = float(dt_s)
        p = {name: float(read_param(spec, params)) for name, spec in _SPECS.items()}
        tau, filt = p["FT_DET_TAU"], p["FT_DET_FILT"]
        af = model.rotors
        pos = af.motor_positions_frd_m()
        d = af.arm_length_m
        self._n = af.n_motors
        self._columns = np.ascontiguousarray(np.stack([np.ones(self._n), -pos[:, 1] / d, pos[:, 0] / d]))
        cfg = np.zeros(_C_J + 9)
        cfg[_C_CT], cfg[_C_ARM], cfg[_C_MASS], cfg[_C_G] = af.thrust_coefficient, d, model.mass_kg, model.gravity_m_s2
        cfg[_C_DECAY] = math.exp(-self.dt_s / tau) if tau > 0.0 else 0.0
        cfg[_C_DECAY_HALF] = math.exp(-0.5 * self.dt_s / tau) if tau > 0.0 else 0.0
        cfg[_C_ALPHA] = 1.0 - math.exp(-self.dt_s / filt) if filt > 0.0 else 1.0
        cfg[_C_EFF], cfg[_C_FIT], cfg[_C_PERSIST] = p["FT_DET_EFF"], p["FT_DET_FIT"], p["FT_DET_TIME"]
        cfg[_C_MIN_T] = p["FT_DET_MIN_T"]
        cfg[_C_J : _C_J + 9] = np.asarray(model.inertia_kg_m2, dtype=float).reshape(-1)
        self._cfg = cfg
        self._mem = np.zeros(_M_SPEEDS + 2 * self._n)
        self._none = np.zeros(self._n)
        self.reset()

    def reset(self) -> None:
        self._mem[:] = 0.0
        self._mem[_M_SPEEDS + self._n :] = math.nan

    @property
    def residual_n(self) -> np.ndarray:
        """The last residual of the lagged model (f, tau_x / d, tau_y / d) [N]."""
        return self._mem[_M_RESIDUAL : _M_RESIDUAL + 3].copy()

    def update(self, state, commanded_speeds_rad_s) -> int | None:
        R = state.R
        have = commanded_speeds_rad_s is not None
        cmd = np.asarray(commanded_speeds_rad_s, dtype=np.float64) if have else self._none
        lost = detector_step(
            self._mem, self._cfg, self._columns, float(state.t_s), state.velocity_ned_m_s, state.omega_frd_rad_s,
            float(R[2, 2]), float(R[0, 2]), float(R[1, 2]), cmd, 1 if have else 0,
        )  # fmt: skip
        return None if lost < 0 else lost + 1
