"""A velocity observer with a constant-disturbance state: the estimator `paper-adaptive` uses to
reject body torques (docs/torque-rejection.md). Pure numba kernels, no state of their own.

For a rate ``y`` (the body rate w [rad/s], or the horizontal velocity [m/s]) whose model is

    y' = m(t) + d,        m known from the command actually realised, d an unknown constant,

the observer is

    yhat' = m + dhat + L (y - yhat),        dhat' = gamma (y - yhat).                 (DO-1)

With ``e = y - yhat`` and ``d~ = d - dhat``: ``e' = d~ - L e``, ``d~' = -gamma e`` (d constant), and
``V = e^2 / 2 + d~^2 / (2 gamma)`` has ``V' = -L e^2 <= 0`` (LaSalle: e -> 0, then d~ -> 0). The
error system is linear and autonomous, ``e'' + L e' + gamma e = 0``: ``L = 2 w_o``, ``gamma = w_o^2``
make it critically damped with bandwidth ``w_o``. It does not depend on the control law at all,
which is why the estimate can be subtracted from the law's command (certainty equivalence)
without changing the law's own loop once the estimate has converged.

Discretised with the control period dt (forward Euler, the measurement at the start of the
period, the command held over it, as the observer of the thrust adaptation). Each component of
``dhat`` is clipped to ``[-d_max, d_max]`` (projection: a bounded estimate whatever the data).
"""

from __future__ import annotations

from sitl_common.jit import njit


@njit
def observer_correct(y_hat, d_hat, y, gamma, dt_s, d_max, e_out):
    """Measurement step of (DO-1): ``e = y - yhat`` into ``e_out``, ``dhat += gamma e dt`` (clipped).

    ``y_hat``, ``d_hat``, ``y``, ``e_out``: arrays of the same length, updated in place.
    """
    for i in range(y.shape[0]):
        e = y[i] - y_hat[i]
        e_out[i] = e
        d = d_hat[i] + gamma * e * dt_s
        d_hat[i] = min(d_max, max(-d_max, d))


@njit
def observer_predict(y_hat, d_hat, e, model_rate, dt_s, gain_L):
    """Time step of (DO-1) over one period: ``yhat += dt (m + dhat + L e)`` (in place)."""
    for i in range(y_hat.shape[0]):
        y_hat[i] += dt_s * (model_rate[i] + d_hat[i] + gain_L * e[i])
