"""Case 1, the low-speed circle (eq. (29), Figs. 4-6): per-run claims and the comparisons of the
paper's law with PID and Lee, on the tether (paper-1) and without it (paper-1-free)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from gcs_tools.claims.base import (
    OURS,
    Claim,
    _between,
    _Builder,
    _cmp,
    _fmt,
    _le,
    _lt,
    _settle_reason,
    _trivial_z,
)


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
