"""Beyond the paper (issue 11): the vehicle in turbulence and with a degraded rotor, targets as
claims (set before the runs: a well-behaved hover or circle under these disturbances), and
paper-adaptive against the others where the issue expects it to absorb the degraded motor."""

from __future__ import annotations

from collections.abc import Callable

from gcs_tools.claims.base import Claim, _Builder, _target, adaptive_vs_others

HOVER_TURBULENCE = "hover-turbulence"  # config/scenarios/hover-turbulence.yaml
CIRCLE_MOTOR_DEGRADED = "circle-motor-degraded"  # config/scenarios/circle-motor-degraded.yaml
HOVER_MOTOR_DEGRADED = "hover-motor-degraded"  # config/scenarios/hover-motor-degraded.yaml (issue 19)
HOVER_COM_OFFSET = "hover-com-offset"  # config/scenarios/hover-com-offset.yaml (issue 19)
FIG = "beyond the paper"


def _hover_turbulence(b: _Builder, scenario) -> None:
    """Hold at 2 m in 1.5 m/s Dryden turbulence on a 3 m/s wind, with a 4 m/s gust at 8 s."""
    _target(b, f"{HOVER_TURBULENCE}.pos_peak", "position error peaks below 0.1 m", "pos_err_peak_m", 0.1, "m")
    _target(
        b, f"{HOVER_TURBULENCE}.pos_final", "mean position error below 0.05 m in the last 20 %", "track_err_final_m",
        0.05, "m",
    )  # fmt: skip
    _target(b, f"{HOVER_TURBULENCE}.z_peak", "height error peaks below 0.05 m", "z_err_peak_m", 0.05, "m")


def _circle_motor_degraded(b: _Builder, scenario) -> None:
    """paper-1-free's circle with motor 1 at 70 % from 5 s (SIM_ENGINE_FAIL = 1, SIM_ENGINE_MUL = 0.7)."""
    s = CIRCLE_MOTOR_DEGRADED
    _target(
        b, f"{s}.z_peak", "height error after the degradation peaks below 0.2 m", "z_err_after_event_peak_m", 0.2, "m"
    )
    _target(b, f"{s}.path_final", "mean path error below 0.1 m in the last 20 %", "path_err_final_m", 0.1, "m")
    _target(
        b, f"{s}.att_after", "attitude error stays below 0.2 rad in the 1 s after the degradation",
        "att_err_after_event_max_rad", 0.2, "rad",
    )  # fmt: skip


def _hover_motor_degraded(b: _Builder, scenario) -> None:
    """Hold at 3 m, motor 1 at 60 % from 2 s (issue 19's targets for that row)."""
    s = HOVER_MOTOR_DEGRADED
    _target(b, f"{s}.path_final", "mean position error below 0.05 m in the last 20 %", "path_err_final_m", 0.05, "m")
    _target(b, f"{s}.no_tumble", "no tumble: position error peaks below 1 m", "pos_err_peak_m", 1.0, "m")


def _hover_com_offset(b: _Builder, scenario) -> None:
    """Hold at 3 m with the centre of mass 3 cm forward: a constant 1.18 N m nose-down torque."""
    s = HOVER_COM_OFFSET
    _target(b, f"{s}.path_final", "mean position error below 0.05 m in the last 20 %", "path_err_final_m", 0.05, "m")


def _comparisons(get: Callable) -> list[Claim]:
    """paper-adaptive against paper, Lee and PID on the degraded motor and the CoM offset."""
    final = (("path_err_final_m", "mean path error (last 20 %)", "m"),)
    return [
        *adaptive_vs_others(get, HOVER_MOTOR_DEGRADED, FIG, final),
        *adaptive_vs_others(get, HOVER_COM_OFFSET, FIG, final),
    ] + adaptive_vs_others(
        get,
        CIRCLE_MOTOR_DEGRADED,
        FIG,
        (
            ("path_err_final_m", "mean path error (last 20 %)", "m"),
            ("z_err_after_event_peak_m", "height error peak after the degradation", "m"),
        ),
    )


CASES = {
    HOVER_TURBULENCE: _hover_turbulence,
    CIRCLE_MOTOR_DEGRADED: _circle_motor_degraded,
    HOVER_MOTOR_DEGRADED: _hover_motor_degraded,
    HOVER_COM_OFFSET: _hover_com_offset,
}
comparisons = _comparisons
