"""Case 2, the high-speed circle (eq. (30)-(31), Figs. 7-9): 2a on the tether, 2b with drag, 2c with
the mass change."""

from __future__ import annotations

from gcs_tools.claims.base import (
    OURS,
    _between,
    _Builder,
    _fmt,
    _le,
    _lt,
    _settle_reason,
)


def _drag_n(scenario, speed: float | None) -> float | None:
    """Eq. (4) drag magnitude mu1 |v| + mu2 |v|^2 [N] of the scenario at ``speed``."""
    drag = getattr(getattr(scenario, "environment", None), "drag", None)
    if drag is None or speed is None:
        return None
    return drag[0] * speed + drag[1] * speed * speed


# --- per-run claims ----------------------------------------------------------------------------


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
    rel_pct = None if sb in (None, 0.0) or sa is None else 100.0 * abs(sa - sb) / sb
    b.add(
        "case2c.speed_unaffected",
        "Fig. 9",
        "the mass change has almost no effect on speed (< 5 % change)",
        "~0 %",
        rel_pct,
        "%",
        _lt(5.0),
        lambda: f"mean speed {_fmt(sb, 'm/s')} in the second before the change, {_fmt(sa, 'm/s')} at the end",
    )
    ab, aa = m["att_err_before_event_max_rad"], m["att_err_after_event_max_rad"]
    rise = None if ab is None or aa is None else aa - ab
    b.add(
        "case2c.att_unaffected",
        "Fig. 9",
        "the mass change has almost no effect on attitude (peak error rises < 0.05 rad)",
        "~0 rad",
        rise,
        "rad",
        _lt(0.05),
        lambda: f"peak attitude error {_fmt(ab, 'rad')} before, {_fmt(aa, 'rad')} in the second after the change",
    )
