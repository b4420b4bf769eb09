"""Case 3, the flip from 178 deg (eq. (32), Figs. 10-11): per-run claims and the paper's law against
Lee, with rotors and with the ideal actuator."""

from __future__ import annotations

from collections.abc import Callable

from gcs_tools.claims.base import (
    OURS,
    Claim,
    _Builder,
    _cmp,
    _fmt,
    _le,
    _lt,
    _settle_reason,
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
