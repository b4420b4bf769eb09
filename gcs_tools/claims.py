"""The paper's claims (Section 4, Figures 4-11) as data, checked against measured metrics.

Each claim carries the paper's text and value, the measured value, whether it holds, and, where it
does not, a reason built from the measured numbers (the text may explain known physics, but no
outcome is written down in advance). Claims about one run are in :func:`evaluate_claims`; claims
that compare controllers (Figures 4-6 in case 1, Figures 10-11 in case 3) are in
:func:`evaluate_comparisons`, which the ``--all`` run calls with every controller's metrics.

Tolerances that the paper leaves implicit ("converges to 0") are stated in each claim's text.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, replace
from typing import Any

OURS = ("paper", "paper-adaptive")  # the paper's law and its adaptive variant


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and its check.

    Attributes:
        id: stable key, e.g. 'case1.att_0p05_1s'.
        figure: the paper's figure ('Fig. 4').
        scenario, controller: the run(s) it is about ('paper vs pid' for comparisons).
        text: the claim, with the tolerance used where the paper leaves it implicit.
        paper_value: the paper's number or range, as text.
        measured: the measured number (None when it does not exist, e.g. never settled).
        unit: unit of ``measured``.
        holds: True/False; None when it could not be evaluated.
        reason: why it does not hold (None when it holds).
        note: context worth reading even when it holds.
        trivial: it holds without the law doing anything (e.g. a signal that starts inside its
            band): reported as 'holds trivially' and counted apart.
    """

    id: str
    figure: str
    scenario: str
    controller: str
    text: str
    paper_value: str
    measured: float | None
    unit: str
    holds: bool | None
    reason: str | None = None
    note: str | None = None
    trivial: bool = False

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if isinstance(d["measured"], float) and not math.isfinite(d["measured"]):
            d["measured"] = None
        return d


def _fmt(value: float | None, unit: str = "", digits: int = 3) -> str:
    if value is None:
        return "n/a"
    return f"{value:.{digits}g} {unit}".rstrip()


def _settle_reason(value: float | None, tol_text: str, final: float | None, unit: str) -> str:
    if value is None:
        return f"never stayed {tol_text} until the end of the run (final mean {_fmt(final, unit)})"
    return f"stayed {tol_text} only from t = {value:.2f} s"


class _Builder:
    """Collects the claims of one run with a short, uniform call per claim."""

    def __init__(
        self, scenario: str, controller: str, metrics: Mapping[str, Any], metadata: Mapping[str, Any] | None = None
    ):
        self.scenario, self.controller, self.m, self.metadata = scenario, controller, metrics, metadata
        self.claims: list[Claim] = []

    def add(
        self,
        id: str,
        figure: str,
        text: str,
        paper_value: str,
        measured: float | None,
        unit: str,
        ok: Callable[[float | None], bool],
        reason: Callable[[], str] | None = None,
        note: str | None = None,
    ) -> None:
        if self.m.get("diverged"):
            holds, why = False, f"the run diverged at t = {_fmt(self.m.get('diverge_t_s'), 's')}"
        else:
            holds = bool(ok(measured))
            why = None
            if not holds:
                why = reason() if reason is not None else f"measured {_fmt(measured, unit)}; paper: {paper_value}"
        self.claims.append(
            Claim(id, figure, self.scenario, self.controller, text, paper_value, measured, unit, holds, why, note)
        )


Z_START_NOTE = "z starts on its target (eq. 29 starts on the circle), so there is nothing to converge"


def _trivial_z(claim: Claim, m: Mapping[str, Any]) -> Claim:
    """A z-convergence claim of a run whose z never left its band (z_settle_s == 0) holds trivially."""
    if not (claim.holds and m.get("z_settle_s") == 0.0):
        return claim
    note = Z_START_NOTE if claim.note is None else f"{Z_START_NOTE}; {claim.note}"
    return replace(claim, trivial=True, note=note)


def _le(limit: float) -> Callable[[float | None], bool]:
    return lambda v: v is not None and v <= limit


def _lt(limit: float) -> Callable[[float | None], bool]:
    return lambda v: v is not None and v < limit


def _between(lo: float, hi: float) -> Callable[[float | None], bool]:
    return lambda v: v is not None and lo <= v <= hi


def _drag_n(scenario, speed: float | None) -> float | None:
    """Eq. (4) drag magnitude mu1 |v| + mu2 |v|^2 [N] of the scenario at ``speed``."""
    drag = getattr(getattr(scenario, "environment", None), "drag", None)
    if drag is None or speed is None:
        return None
    return drag[0] * speed + drag[1] * speed * speed


# --- per-run claims ----------------------------------------------------------------------------


def _paper_gains(metadata: Mapping[str, Any] | None) -> dict[str, float] | None:
    """k_v, k_p (eq. 9) and k_R of the paper's law in a run: the autopilot's defaults with the
    run's parameter overrides (``metadata['params']``); None when they cannot be known."""
    from autopilot.param_table import make_param_store  # lazy: only case 1's explanations need it
    from sitl_common.params import ParamError

    meta = metadata or {}
    try:
        p = make_param_store(meta.get("params") or {})
    except ParamError:
        return None
    k_p = float(p["PAP_KP"])
    if p["PAP_KP_LIT"]:  # the paper-literal 1/dt
        rate = meta.get("control_rate_hz")
        if not rate:
            return None
        k_p = float(rate)
    return {"k_v": float(p["PAP_KV"]), "k_p": k_p, "k_R": float(p["PAP_KR"])}


GRAVITY_M_S2 = 9.81
ON_PATH_TOL_M = 0.05  # a tethered run within this of the circle is 'on the circle' (metrics' path band)


def _case1_physics(m: Mapping[str, Any], scenario, gains: Mapping[str, float] | None) -> dict[str, str]:
    """Why case 1 turns out as it does with the paper's law, from the measured metrics.

    Keys: 'path' (how the vehicle keeps to the circle), 'lag' (why it lags x_d(t) as it does),
    'att' (the attitude error it keeps). Empty strings where a number is missing.
    """
    out = {"path": "", "lag": "", "att": ""}
    traj = getattr(scenario, "trajectory", None)
    u, rho = m.get("speed_final_mps"), m.get("radius_final_m")
    if traj is None or traj.type != "circle" or u is None or rho is None or rho <= 0.0:
        return out
    r, w = float(traj.radius_m), abs(float(traj.omega_rad_s))
    tether = scenario.environment.tether
    if tether is not None:
        mass, tension = m.get("mass_initial_kg"), m.get("tether_tension_max_n")
        if mass is not None and tension is not None:
            out["path"] = (
                f"the {tether.length_m:g} m tether holds the radius "
                f"and carries the centripetal force m u^2 / l_t = {mass * u * u / tether.length_m:.2f} N "
                f"(max tension {tension:.2f} N), which eq. (20) (no acceleration feed-forward) does not command"
            )
        path = m.get("path_err_final_m")
        if gains is not None and path is not None and path < ON_PATH_TOL_M:
            out["lag"] = (
                f"on the circle eq. (9)'s nearest point moves with the vehicle and v1 = x_d'(t1), so the lag "
                f"stops growing at what the vehicle lost spinning up from v0 = 0: with a_d = k_v (v1 - v), "
                f"|v| = r w (1 - exp(-k_v t)) loses 1/k_v = {1.0 / gains['k_v']:.3f} s"
            )
        out["att"] = (
            f"the tether, not the thrust, makes the centripetal force, so R_d ends level and does not turn: "
            f"final mean error {_fmt(m['att_err_final_rad'], 'rad')}"
        )
        return out
    e = rho - r
    rate = u / rho
    out["lag"] = (
        f"eq. (9)'s nearest-point reference converges to the path, not to the schedule: the vehicle flies "
        f"at {u:.3f} m/s on a {rho:.3f} m radius, i.e. at {rate:.3f} rad/s against w = {w:.3f} rad/s, "
        f"so it falls behind x_d(t) by a further {1.0 - rate / w:.3f} s every second"
    )
    if gains is not None:
        kvkp = gains["k_v"] * gains["k_p"]
        predicted = -r / 2 + math.sqrt(r * r / 4 + u * u / kvkp)
        out["path"] = (
            f"eq. (20) has no acceleration feed-forward: the centripetal u^2 / (r + e) comes only from a "
            f"standing radial error e, k_v k_p e = u^2 / (r + e), i.e. e (r + e) = u^2 / (k_v k_p): "
            f"{predicted:.3f} m outside predicted (k_v k_p = {kvkp:g} 1/s^2), {e:.3f} m measured"
        )
        tilt = math.atan(u * u / (rho * GRAVITY_M_S2))
        out["att"] = (
            f"without the tether the thrust must tilt atan(u^2 / ((r + e) g)) = {math.degrees(tilt):.1f} deg "
            f"toward the centre, a tilt that turns with the vehicle at {rate:.3f} rad/s; eq. (15)'s "
            f"w_d = k_R e_R has no rate feed-forward, so it follows with a standing error tilt * rate / k_R "
            f"= {tilt * rate / gains['k_R']:.4f} rad (final mean {_fmt(m['att_err_final_rad'], 'rad')})"
        )
        if m.get("att_err_final_rad") is not None:
            out["att"] += f", which fills {100 * m['att_err_final_rad'] / 0.01:.0f} % of the 0.01 rad band"
    return out


def _join(*parts: str) -> str | None:
    text = "; ".join(p for p in parts if p)
    return text or None


def _case1(b: _Builder, scenario) -> None:
    m, ctrl = b.m, b.controller
    why = _case1_physics(m, scenario, _paper_gains(b.metadata)) if ctrl in OURS else {}
    if ctrl in OURS or ctrl == "lee":
        b.add(
            "case1.att_0p05_1s",
            "Fig. 4",
            "attitude error falls below 0.05 rad within 1 s and stays",
            "< 1 s",
            m["att_err_settle_0p05_s"],
            "s",
            _le(1.0),
            lambda: _settle_reason(m["att_err_settle_0p05_s"], "below 0.05 rad", m["att_err_final_rad"], "rad"),
        )
        settle = _settle_reason(m["att_err_settle_0p01_s"], "below 0.01 rad", m["att_err_final_rad"], "rad")
        b.add(
            "case1.att_zero_2s",
            "Fig. 4",
            "attitude error converges to 0 (< 0.01 rad) within 2 s",
            "< 2 s",
            m["att_err_settle_0p01_s"],
            "s",
            _le(2.0),
            lambda: _join(settle, why.get("att", "")),
            note=(why.get("att") or None) if _le(2.0)(m["att_err_settle_0p01_s"]) else None,  # else in the reason
        )
    if ctrl == "pid":
        b.add(
            "case1.pid_att_final",
            "Fig. 4(b)",
            "PID attitude error finally stays in (0.01, 0.02) rad",
            "0.01-0.02 rad",
            m["att_err_final_rad"],
            "rad",
            _between(0.01, 0.02),
        )
    if ctrl in OURS:
        b.add(
            "case1.z_2s",
            "Fig. 5",
            "z converges to 0 (|z - z_d| < 0.05 m) within 2 s",
            "< 2 s",
            m["z_settle_s"],
            "s",
            _le(2.0),
            lambda: _settle_reason(m["z_settle_s"], "within 0.05 m in z", m["z_err_final_m"], "m"),
        )
        b.claims[-1] = _trivial_z(b.claims[-1], m)
        lag = m["lag_final_s"]
        b.add(
            "case1.latency_1s",
            "Fig. 5",
            "position response latency behind x_d(t) is below 1 s",
            "< 1 s",
            lag,
            "s",
            _lt(1.0),
            lambda: _join(f"the vehicle trails x_d(t) by {_fmt(lag, 's')} at the end", why.get("lag", "")),
            note=_join(
                f"the vehicle ends {_fmt(m['path_err_final_m'], 'm')} from the circle and "
                f"{_fmt(m['track_err_final_m'], 'm')} ({_fmt(lag, 's')}) behind x_d(t)",
                why.get("lag", "") if _lt(1.0)(lag) else "",  # else in the reason
                why.get("path", ""),
            ),
        )
        b.add(
            "case1.speed_3s",
            "Fig. 6",
            "speed |v| converges to r*w (within 10 %) within 3 s",
            "< 3 s",
            m["speed_settle_s"],
            "s",
            _le(3.0),
            lambda: _settle_reason(m["speed_settle_s"], "within 10 % of r*w", m["speed_final_mps"], "m/s"),
        )


def _case2a(b: _Builder, scenario) -> None:
    if b.controller not in OURS:
        return
    m = b.m
    b.add(
        "case2a.speed_10p5",
        "Fig. 7",
        "speed accelerates to the desired 10.5 m/s (within 5 %)",
        "10.5 m/s",
        m["speed_final_mps"],
        "m/s",
        _between(0.95 * 10.5, 1.05 * 10.5),
    )
    b.add(
        "case2a.z_4s",
        "Fig. 7",
        "z error stabilises at 0 (< 0.05 m) within 4 s",
        "< 4 s",
        m["z_settle_s"],
        "s",
        _le(4.0),
        lambda: _settle_reason(m["z_settle_s"], "within 0.05 m in z", m["z_err_final_m"], "m"),
    )
    b.add(
        "case2a.att_0p1_1s",
        "Fig. 7",
        "attitude error falls below 0.1 rad within 1 s",
        "< 1 s",
        m["att_err_settle_s"],
        "s",
        _le(1.0),
        lambda: _settle_reason(m["att_err_settle_s"], "below 0.1 rad", m["att_err_final_rad"], "rad"),
    )
    b.add(
        "case2a.att_zero_8s",
        "Fig. 7",
        "attitude error converges to 0 (< 0.01 rad) within 8 s",
        "< 8 s",
        m["att_err_settle_0p01_s"],
        "s",
        _le(8.0),
        lambda: _settle_reason(m["att_err_settle_0p01_s"], "below 0.01 rad", m["att_err_final_rad"], "rad"),
    )


def _case2b(b: _Builder, scenario) -> None:
    if b.controller not in OURS:
        return
    m = b.m
    speed = m["speed_final_mps"]

    def speed_reason() -> str:
        text = f"measured {_fmt(speed, 'm/s')}"
        drag = _drag_n(scenario, speed)
        if speed is not None and drag is not None and speed > 8.0:
            mass = m.get("mass_initial_kg")
            share = ""
            if mass is not None:
                share = f" ({100 * drag / (mass * 9.81):.1f} % of the {mass:g} kg vehicle's weight)"
            text += (
                f"; the eq. (31) drag at that speed is only {drag:.2f} N{share}, which a small tilt of "
                f"the thrust cancels, so the speed loop keeps |v| near r*w; drag this weak cannot slow "
                f"it to 7-8 m/s (paper-notes estimate that ~14x more is needed)"
            )
        return text

    b.add(
        "case2b.speed_7_8",
        "Fig. 8",
        "with drag, speed stabilises in (7, 8) m/s",
        "7-8 m/s",
        speed,
        "m/s",
        _between(7.0, 8.0),
        speed_reason,
    )
    b.add(
        "case2b.att_amp_0p1",
        "Fig. 8",
        "attitude error oscillation stays below 0.1 rad (last 20 %)",
        "< 0.1 rad",
        m["att_err_final_max_rad"],
        "rad",
        _lt(0.1),
    )
    b.add(
        "case2b.follows_path",
        "Fig. 8",
        "still follows the desired path (mean path error < 0.1 m, last 20 %)",
        "follows",
        m["path_err_final_m"],
        "m",
        _lt(0.1),
    )


def _case2c(b: _Builder, scenario) -> None:
    if b.controller not in OURS:
        return
    m = b.m
    zmax = m["z_err_final_max_m"]

    def z_reason() -> str:
        text = f"|z - z_d| reaches {_fmt(zmax, 'm')} in the last 20 %"
        mb, ma = m["mass_before_event_kg"], m["mass_after_event_kg"]
        if mb is not None and ma is not None and ma > mb:
            text += (
                f"; the law has no integral term and still assumes the design mass, so the extra "
                f"{(ma - mb) * 9.81:.1f} N of weight is held only by a standing error"
            )
        return text

    b.add(
        "case2c.z_0p2",
        "Fig. 9",
        "after the mass change at 5 s the z error stabilises within 0.2 m",
        "< 0.2 m",
        zmax,
        "m",
        _lt(0.2),
        z_reason,
    )
    sb, sa = m["speed_before_event_mps"], m["speed_after_event_mps"]
    rel = None if sb in (None, 0.0) or sa is None else abs(sa - sb) / sb
    b.add(
        "case2c.speed_unaffected",
        "Fig. 9",
        "the mass change has almost no effect on speed (< 5 % change)",
        "~0",
        rel,
        "",
        _lt(0.05),
        lambda: f"mean speed {_fmt(sb, 'm/s')} in the second before the change, {_fmt(sa, 'm/s')} at the end",
    )
    ab, aa = m["att_err_before_event_max_rad"], m["att_err_after_event_max_rad"]
    rise = None if ab is None or aa is None else aa - ab
    b.add(
        "case2c.att_unaffected",
        "Fig. 9",
        "the mass change has almost no effect on attitude (peak error rises < 0.05 rad)",
        "~0",
        rise,
        "rad",
        _lt(0.05),
        lambda: f"peak attitude error {_fmt(ab, 'rad')} before, {_fmt(aa, 'rad')} in the second after the change",
    )


def _case3(b: _Builder, scenario) -> None:
    m, ctrl = b.m, b.controller
    ideal = getattr(scenario, "actuator", "motors") == "ideal-wrench"
    label = " (idealised actuator: negative thrust allowed)" if ideal else ""

    def fall_reason(base: str) -> Callable[[], str]:
        """Why the vehicle fell while righting itself, from the logged thrust and height."""

        def reason() -> str:
            text = base
            tmin, below = m["thrust_min_n"], m["z_below_max_m"]
            if tmin is None or below is None or below <= 0.0:
                return text
            if tmin > 0.01 * (m.get("thrust_max_n") or 0.0):
                text += (
                    f"; the thrust never fell below {tmin:.2f} N (the paper's f_d = "
                    f"|m (g e3 - a_d)| is a norm, never negative), so while the vehicle was upside down its thrust "
                    f"pushed it down: it fell {below:.2f} m below x_d before it had righted itself"
                )
            elif not ideal:
                text += (
                    f"; the thrust hit the rotors' floor f >= 0 (eq. (7)), so while upside down the "
                    f"vehicle could not hold height: it fell {below:.2f} m below x_d (paper-3-ideal "
                    f"shows an actuator that can push)"
                )
            else:
                text += f"; it fell {below:.2f} m below x_d while righting itself"
            return text

        return reason

    if ctrl in OURS:
        b.add(
            "case3.att_zero_2s",
            "Fig. 10",
            "attitude error converges to 0 (< 0.01 rad) within 2 s" + label,
            "< 2 s",
            m["att_err_settle_0p01_s"],
            "s",
            _le(2.0),
            lambda: _settle_reason(m["att_err_settle_0p01_s"], "below 0.01 rad", m["att_err_final_rad"], "rad"),
        )
        b.add(
            "case3.pos_2s",
            "Fig. 10",
            "position error converges to 0 (< 0.05 m) within 2 s" + label,
            "< 2 s",
            m["pos_settle_s"],
            "s",
            _le(2.0),
            fall_reason(_settle_reason(m["pos_settle_s"], "within 0.05 m", m["track_err_final_m"], "m")),
        )
        b.add(
            "case3.overshoot_0p08",
            "Fig. 10",
            "maximum position-error overshoot below 0.08 m" + label,
            "< 0.08 m",
            m["pos_err_peak_m"],
            "m",
            _lt(0.08),
            fall_reason(f"peak position error {_fmt(m['pos_err_peak_m'], 'm')}"),
        )
    if ctrl == "lee":
        b.add(
            "case3.lee_att_1s",
            "Fig. 11",
            "Lee: attitude error converges to 0 (< 0.01 rad) within 1 s" + label,
            "< 1 s",
            m["att_err_settle_0p01_s"],
            "s",
            _le(1.0),
            lambda: _settle_reason(m["att_err_settle_0p01_s"], "below 0.01 rad", m["att_err_final_rad"], "rad"),
        )
        settle = m["pos_settle_s"]
        b.add(
            "case3.lee_pos_5s",
            "Fig. 11",
            "Lee: position settling time (0.05 m band) is over 5 s" + label,
            "> 5 s",
            settle,
            "s",
            lambda v: v is None or v > 5.0,
            lambda: f"settled within 0.05 m at t = {_fmt(settle, 's')}",
            note="did not settle within the run" if settle is None else None,
        )
        b.add(
            "case3.lee_overshoot_0p09",
            "Fig. 11",
            "Lee: maximum position-error overshoot is over 0.09 m" + label,
            "> 0.09 m",
            m["pos_err_peak_m"],
            "m",
            lambda v: v is not None and v > 0.09,
        )


CIRCLE_WIND_MASS = "circle-wind-mass"  # beyond the paper (issue 15), config/scenarios/circle-wind-mass.yaml


def _hold_tilt_limit_deg(mass_kg: float | None) -> float | None:
    """Tilt [deg] beyond which the paper vehicle's rotors at full speed can no longer hold the
    weight of ``mass_kg``: acos(m g / f_max), f_max = n c_T w_max^2 (config/vehicles)."""
    if mass_kg is None:
        return None
    from sitl_common.vehicle_config import DEFAULT_VEHICLE, load_vehicle

    v = load_vehicle(DEFAULT_VEHICLE)
    f_max = v.airframe.n_motors * v.airframe.thrust_coefficient * v.motor.max_speed_rad_s**2
    return math.degrees(math.acos(min(1.0, mass_kg * v.gravity_m_s2 / f_max)))


def _circle_wind_mass(b: _Builder, scenario) -> None:
    """Issue 15's targets on a circle the paper did not fly (2 m/s, no tether, eq. (31) drag, 2 m/s
    wind, 4 -> 6 kg at 5 s), checked for every controller; the comparisons are in
    :func:`evaluate_comparisons`."""
    m = b.m
    fig = "beyond the paper"

    def missed(key: str, unit: str, target: str) -> Callable[[], str]:
        return lambda: f"measured {_fmt(m[key], unit)}; target {target}"

    b.add(
        "circle-wind-mass.path_0p05",
        fig,
        "target: mean path error below 0.05 m in the last 20 % (no tether: the law makes the 2 m/s^2 "
        "centripetal acceleration itself)",
        "< 0.05 m",
        m["path_err_final_m"],
        "m",
        _lt(0.05),
        missed("path_err_final_m", "m", "< 0.05 m"),
    )
    b.add(
        "circle-wind-mass.z_0p05",
        fig,
        "target: mean z error below 0.05 m in the last 20 % (the mass grew 4 -> 6 kg at 5 s)",
        "< 0.05 m",
        m["z_err_final_m"],
        "m",
        _lt(0.05),
        missed("z_err_final_m", "m", "< 0.05 m"),
    )
    b.add(
        "circle-wind-mass.z_peak_0p1",
        fig,
        "target: z error after the mass change peaks below 0.1 m",
        "< 0.1 m",
        m["z_err_after_event_peak_m"],
        "m",
        _lt(0.1),
        missed("z_err_after_event_peak_m", "m", "< 0.1 m"),
    )
    limit = _hold_tilt_limit_deg(m.get("mass_after_event_kg"))
    b.add(
        "circle-wind-mass.tilt",
        fig,
        "target: tilt stays within the vehicle's limit, the tilt at which full rotor thrust still "
        f"holds the final weight ({_fmt(limit, 'deg')})",
        f"< {_fmt(limit, 'deg')}",
        m["tilt_max_deg"],
        "deg",
        (lambda v: False) if limit is None else _lt(limit),
        missed("tilt_max_deg", "deg", f"< {_fmt(limit, 'deg')}"),
    )


_CASES: dict[str, Callable[[_Builder, Any], None]] = {
    "paper-1": _case1,
    "paper-1-free": _case1,
    "paper-2a": _case2a,
    "paper-2b": _case2b,
    "paper-2c": _case2c,
    "paper-3": _case3,
    "paper-3-ideal": _case3,
    CIRCLE_WIND_MASS: _circle_wind_mass,
}


def evaluate_claims(
    scenario, controller: str, metrics: Mapping[str, Any], metadata: Mapping[str, Any] | None = None
) -> list[Claim]:
    """The paper's claims about one run of ``scenario`` with ``controller`` (may be empty).

    ``metadata`` (the run log's) gives the run's parameter overrides and control rate, from which
    the explanations of case 1 take the gains; without it the autopilot's defaults are assumed.
    """
    name = getattr(scenario, "name", str(scenario))
    case = _CASES.get(name)
    if case is None:
        return []
    b = _Builder(name, controller, metrics, metadata)
    case(b, scenario)
    return b.claims


# --- comparisons between controllers ----------------------------------------------------------


def _inf(v: float | None) -> float:
    return math.inf if v is None else float(v)


def _cmp(
    id: str,
    figure: str,
    scenario: str,
    pair: str,
    text: str,
    a: float | None,
    b: float | None,
    unit: str,
    a_name: str,
    b_name: str,
    none_is_inf: bool = True,
    diverged: tuple[bool, bool] = (False, False),
) -> Claim:
    """Claim 'a < b' (smaller is better for ``a_name``)."""
    av, bv = (_inf(a), _inf(b)) if none_is_inf else (a, b)
    if diverged[0]:
        return Claim(
            id, figure, scenario, pair, text, f"{a_name} < {b_name}", a, unit, False, f"the {a_name} run diverged"
        )
    if diverged[1]:
        return Claim(
            id,
            figure,
            scenario,
            pair,
            text,
            f"{a_name} < {b_name}",
            a,
            unit,
            True,
            None,
            f"the {b_name} run diverged ({a_name}: {_fmt(a, unit)})",
        )
    if av is None or bv is None:
        return Claim(id, figure, scenario, pair, text, f"{a_name} < {b_name}", a, unit, None, "a value is missing")
    holds = av < bv
    values = f"{a_name}: {_fmt(a, unit)}, {b_name}: {_fmt(b, unit)}"
    if a is None or b is None:
        values += " (n/a: never settled)"
    return Claim(
        id,
        figure,
        scenario,
        pair,
        text,
        f"{a_name} < {b_name}",
        a,
        unit,
        holds,
        None if holds else values,
        values if holds else None,
    )


def evaluate_comparisons(metrics_by_run: Mapping[tuple[str, str], Mapping[str, Any]]) -> list[Claim]:
    """Claims that compare controllers, from ``{(scenario, controller): metrics}``.

    Case 1 (Figs. 4-6), on the tether (paper-1) and without it (paper-1-free): paper vs PID vs
    Lee; case 3 and its ideal-wrench variant (Figs. 10-11): paper vs Lee; beyond the paper,
    circle-wind-mass: paper-adaptive vs paper, Lee and PID. A comparison whose runs are missing
    is left out.
    """
    out: list[Claim] = []
    get = metrics_by_run.get
    for scen, key in (("paper-1", "case1"), ("paper-1-free", "case1-free")):
        out.extend(_case1_comparisons(get, scen, key))
    out.extend(_case3_comparisons(get))
    out.extend(_circle_wind_mass_comparisons(get))
    return out


def _case1_comparisons(get, scen: str, key: str) -> list[Claim]:
    """Figs. 4-6 on the runs of ``scen``; claim ids start with ``key``."""
    out: list[Claim] = []
    p, pid, lee = get((scen, "paper")), get((scen, "pid")), get((scen, "lee"))
    if p is not None and pid is not None:
        dv = (bool(p["diverged"]), bool(pid["diverged"]))
        out.append(
            _cmp(
                f"{key}.cmp.z_faster_pid",
                "Fig. 5",
                scen,
                "paper vs pid",
                "z converges faster with the paper's law than with PID (settle time, 0.05 m)",
                p["z_settle_s"],
                pid["z_settle_s"],
                "s",
                "paper",
                "pid",
                diverged=dv,
            )
        )
        out[-1] = _trivial_z(out[-1], p)
        out.append(
            _cmp(
                f"{key}.cmp.latency_pid",
                "Fig. 5",
                scen,
                "paper vs pid",
                "position latency behind x_d(t) is smaller with the paper's law than with PID",
                p["lag_final_s"],
                pid["lag_final_s"],
                "s",
                "paper",
                "pid",
                none_is_inf=False,
                diverged=dv,
            )
        )
        out.append(
            _cmp(
                f"{key}.cmp.speed_settle_pid",
                "Fig. 6",
                scen,
                "paper vs pid",
                "PID's speed responds more slowly (settle time within 10 % of r*w)",
                p["speed_settle_s"],
                pid["speed_settle_s"],
                "s",
                "paper",
                "pid",
                diverged=dv,
            )
        )
        tgt = p["speed_target_mps"]
        ep = None if p["speed_final_mps"] is None else abs(p["speed_final_mps"] - tgt)
        epid = None if pid["speed_final_mps"] is None else abs(pid["speed_final_mps"] - tgt)
        out.append(
            _cmp(
                f"{key}.cmp.speed_error_pid",
                "Fig. 6",
                scen,
                "paper vs pid",
                "PID has the larger steady-state speed error (| mean |v| - r*w |, last 20 %)",
                ep,
                epid,
                "m/s",
                "paper",
                "pid",
                none_is_inf=False,
                diverged=dv,
            )
        )
        out.append(
            _cmp(
                f"{key}.cmp.speed_osc_pid",
                "Fig. 6",
                scen,
                "paper vs pid",
                "PID's speed still oscillates when stable (std of |v|, last 20 %)",
                p["speed_std_final_mps"],
                pid["speed_std_final_mps"],
                "m/s",
                "paper",
                "pid",
                none_is_inf=False,
                diverged=dv,
            )
        )
    if p is not None and lee is not None:
        dv = (bool(p["diverged"]), bool(lee["diverged"]))
        out.append(
            _cmp(
                f"{key}.cmp.z_faster_lee",
                "Fig. 5",
                scen,
                "paper vs lee",
                "z converges faster with the paper's law than with Lee's (settle time, 0.05 m)",
                p["z_settle_s"],
                lee["z_settle_s"],
                "s",
                "paper",
                "lee",
                diverged=dv,
            )
        )
        out[-1] = _trivial_z(out[-1], p)
        out.append(
            _cmp(
                f"{key}.cmp.att_smoother_lee",
                "Fig. 4",
                scen,
                "paper vs lee",
                "the paper's attitude error is smoother than Lee's (total variation)",
                p["att_err_total_variation_rad"],
                lee["att_err_total_variation_rad"],
                "rad",
                "paper",
                "lee",
                none_is_inf=False,
                diverged=dv,
            )
        )
        out.append(
            _cmp(
                f"{key}.cmp.speed_osc_lee",
                "Fig. 6",
                scen,
                "paper vs lee",
                "Lee's speed oscillates more (std of |v|, last 20 %)",
                p["speed_std_final_mps"],
                lee["speed_std_final_mps"],
                "m/s",
                "paper",
                "lee",
                none_is_inf=False,
                diverged=dv,
            )
        )
        out.append(
            _cmp(
                f"{key}.cmp.speed_settle_lee",
                "Fig. 6",
                scen,
                "paper vs lee",
                "Lee's speed takes longer to settle (within 10 % of r*w)",
                p["speed_settle_s"],
                lee["speed_settle_s"],
                "s",
                "paper",
                "lee",
                diverged=dv,
            )
        )
    return out


def _case3_comparisons(get) -> list[Claim]:
    """Figs. 10-11 on paper-3 and paper-3-ideal."""
    out: list[Claim] = []
    for scen in ("paper-3", "paper-3-ideal"):
        p, lee = get((scen, "paper")), get((scen, "lee"))
        if p is None or lee is None:
            continue
        dv = (bool(p["diverged"]), bool(lee["diverged"]))
        out.append(
            _cmp(
                f"{scen}.cmp.pos_settle",
                "Figs. 10-11",
                scen,
                "paper vs lee",
                "position error settles (0.05 m) sooner with the paper's law than with Lee's",
                p["pos_settle_s"],
                lee["pos_settle_s"],
                "s",
                "paper",
                "lee",
                diverged=dv,
            )
        )
        out.append(
            _cmp(
                f"{scen}.cmp.overshoot",
                "Figs. 10-11",
                scen,
                "paper vs lee",
                "the paper's law overshoots less in position than Lee's",
                p["pos_err_peak_m"],
                lee["pos_err_peak_m"],
                "m",
                "paper",
                "lee",
                none_is_inf=False,
                diverged=dv,
            )
        )
    return out


def _circle_wind_mass_comparisons(get) -> list[Claim]:
    """Beyond the paper: paper-adaptive against paper, Lee and PID on circle-wind-mass."""
    out: list[Claim] = []
    ada = get((CIRCLE_WIND_MASS, "paper-adaptive"))
    for other in ("paper", "lee", "pid"):
        o = get((CIRCLE_WIND_MASS, other))
        if ada is None or o is None:
            continue
        dv = (bool(ada["diverged"]), bool(o["diverged"]))
        for key, what, unit in (
            ("path_err_final_m", "mean path error (last 20 %)", "m"),
            ("z_err_after_event_peak_m", "z error peak after the mass change", "m"),
        ):
            out.append(
                _cmp(
                    f"{CIRCLE_WIND_MASS}.cmp.{key}_{other}",
                    "beyond the paper",
                    CIRCLE_WIND_MASS,
                    f"paper-adaptive vs {other}",
                    f"{what} is smaller with paper-adaptive than with {other}",
                    ada[key],
                    o[key],
                    unit,
                    "paper-adaptive",
                    other,
                    none_is_inf=False,
                    diverged=dv,
                )
            )
    return out
