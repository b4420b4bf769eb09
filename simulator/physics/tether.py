"""Tether anchored at the NED origin: the physical constraint model and the paper's eq. (6).

Eq. (5): F_t = f_t p_t with p_t = -x/|x| (towards the anchor); f_t is the tension.

'constraint' (the physical model; see paper-notes.md, erratum 3)
    An inextensible, massless rope of length l_t. Unilateral: slack (zero force) while |x| < l_t.
    On the sphere the tension T is the exact constraint force that keeps |x| = l_t given *all*
    other forces F (gravity, thrust, drag) and the current velocity. With
    C = (x.x - l^2)/2, C' = x.v, C'' = v.v + x.a and a = F/m - T x/(m |x|), requiring the
    Baumgarte-stabilised C'' + 2 k C' + k^2 C = 0 gives::

        T = (m / |x|) (v.v + x.F/m + 2 k x.v + k^2 C)

    (critically damped, k = P_TETHER_STAB [1/s]). On the exact sphere with tangential velocity
    and no drag this is m |v_t|^2/l - F.p_t, i.e. eq. (6). If T < 0 the rope would have to push:
    it is slack instead (T = 0). After each step, :func:`catch_on_sphere` projects x back onto
    the sphere when |x| > l_t and removes outward radial velocity (an inelastic catch: an
    inextensible rope absorbs the radial momentum), so |x| never exceeds l_t by more than the
    round-off of one step.

    Whether the rope is *engaged* is decided once per step, at its start, from the geometry
    (:func:`tether_engaged`: |x| on the sphere within TAUT_REL_TOL), and held over the RK4
    stages; each stage then applies max(T, 0). The intermediate stage points lie O(dt^2) off
    the sphere on either side; switching the rope off at a stage that happens to fall inside it
    would bleed energy out of every step (docs/tuning.md). A rope that becomes taut during a
    step that started inside the sphere is caught at the end of that step.

'paper'
    Eq. (6) literally: f_t = m |v|^2/|x| - (m g e3 . p_t - f R e3 . p_t), applied whenever the
    model is selected: no tension >= 0 clamp (it can push), no drag term, |v| not |v_t|, no drift
    correction. Undefined at x = 0 (division by |x|); this implementation returns zero force there.
"""

from __future__ import annotations

import math

from simulator.physics.layout import (
    P_MASS,
    P_TETHER_LENGTH,
    P_TETHER_MODEL,
    P_TETHER_STAB,
    S_POS,
    S_VEL,
    TETHER_CONSTRAINT,
    TETHER_PAPER,
)
from sitl_common.jit import njit

# |x| >= l (1 - TAUT_REL_TOL) counts as on the sphere: after the projection |x| is within a few
# ulp of l, and RK4 leaves it within ~1e-12 l of it; 1e-7 (0.2 um on 2 m) has a wide margin.
TAUT_REL_TOL = 1e-7


@njit
def tether_engaged(px, py, pz, params):
    """True when the constraint tether may pull at x: its model is on and |x| is on the sphere."""
    if params[P_TETHER_MODEL] != TETHER_CONSTRAINT:
        return False
    r = math.sqrt(px * px + py * py + pz * pz)
    return r >= params[P_TETHER_LENGTH] * (1.0 - TAUT_REL_TOL)


@njit
def constraint_tension(px, py, pz, vx, vy, vz, fx, fy, fz, mass_kg, length_m, stab_1_s):
    """Tension [N] (>= 0) of the taut-rope constraint; F = the other forces, NED [N].

    Returns 0 where the rope would have to push. Valid for an engaged rope (see tether_engaged).
    """
    r2 = px * px + py * py + pz * pz
    r = math.sqrt(r2)
    c = 0.5 * (r2 - length_m * length_m)
    c_dot = px * vx + py * vy + pz * vz
    required = (vx * vx + vy * vy + vz * vz) + (px * fx + py * fy + pz * fz) / mass_kg
    required += 2.0 * stab_1_s * c_dot + stab_1_s * stab_1_s * c
    tension = mass_kg * required / r
    if tension < 0.0:
        return 0.0  # a rope cannot push
    return tension


@njit
def paper_tension(px, py, pz, vx, vy, vz, gx, gy, gz, mass_kg):
    """Eq. (6) f_t [N] (any sign); g = m g e3 - f R e3, the bracket of eq. (6), NED [N].

    Returns 0 at x = 0, where eq. (6) is undefined.
    """
    r = math.sqrt(px * px + py * py + pz * pz)
    if r == 0.0:
        return 0.0
    # p_t = -x / |x|
    g_dot_pt = -(px * gx + py * gy + pz * gz) / r
    return mass_kg * (vx * vx + vy * vy + vz * vz) / r - g_dot_pt


@njit
def tether_force(px, py, pz, vx, vy, vz, fx, fy, fz, gx, gy, gz, engaged, params):
    """Tether force for the selected model.

    f = all other forces (gravity, thrust, drag), g = gravity + thrust only (eq. 6), NED [N];
    engaged: the constraint rope is taut-capable over this step (ignored by the paper model).
    Returns (F_t x, y, z [N, NED], tension [N], taut 1.0/0.0).
    """
    model = params[P_TETHER_MODEL]
    if model == TETHER_CONSTRAINT and engaged:
        tension = constraint_tension(
            px,
            py,
            pz,
            vx,
            vy,
            vz,
            fx,
            fy,
            fz,
            params[P_MASS],
            params[P_TETHER_LENGTH],
            params[P_TETHER_STAB],
        )
    elif model == TETHER_PAPER:
        tension = paper_tension(px, py, pz, vx, vy, vz, gx, gy, gz, params[P_MASS])
    else:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    if tension == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    r = math.sqrt(px * px + py * py + pz * pz)
    k = -tension / r  # F_t = f_t p_t, p_t = -x/|x|
    return k * px, k * py, k * pz, tension, 1.0


@njit
def catch_on_sphere(state, params):
    """Drift correction of the constraint model after a step (in place).

    Projects x onto the sphere when |x| > l_t and removes the outward radial velocity.
    """
    if params[P_TETHER_MODEL] != TETHER_CONSTRAINT:
        return
    px = state[S_POS + 0]
    py = state[S_POS + 1]
    pz = state[S_POS + 2]
    r = math.sqrt(px * px + py * py + pz * pz)
    length = params[P_TETHER_LENGTH]
    if r <= length:
        return
    ux = px / r
    uy = py / r
    uz = pz / r
    state[S_POS + 0] = length * ux
    state[S_POS + 1] = length * uy
    state[S_POS + 2] = length * uz
    v_radial = state[S_VEL + 0] * ux + state[S_VEL + 1] * uy + state[S_VEL + 2] * uz
    if v_radial > 0.0:
        state[S_VEL + 0] -= v_radial * ux
        state[S_VEL + 1] -= v_radial * uy
        state[S_VEL + 2] -= v_radial * uz
