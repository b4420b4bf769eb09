"""The paper's claims (Section 4, Figures 4-11) as data, checked against measured metrics.

Each claim carries the paper's text and value, the measured value, whether it holds, and, where it
does not, a reason built from the measured numbers (the text may explain known physics, but no
outcome is written down in advance). Claims about one run are in :func:`evaluate_claims`; claims
that compare controllers (Figures 4-6 in case 1, Figures 10-11 in case 3) are in
:func:`evaluate_comparisons`, which the ``--all`` run calls with every controller's metrics.

Tolerances that the paper leaves implicit ("converges to 0") are stated in each claim's text.
Each case lives in its own module (``case1``, ``case2``, ``case3``, ``beyond``, ``rotor_loss``, ...); ``base`` is what
they share.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from gcs_tools.claims.base import Claim, _Builder
from gcs_tools.claims.beyond import CIRCLE_WIND_MASS, _circle_wind_mass, _circle_wind_mass_comparisons
from gcs_tools.claims.case1 import _case1, _case1_comparisons
from gcs_tools.claims.case2 import _case2a, _case2b, _case2c
from gcs_tools.claims.case3 import _case3, _case3_comparisons
from gcs_tools.claims.curves import CASES as CURVE_CASES
from gcs_tools.claims.disturbed import CASES as DISTURBED_CASES
from gcs_tools.claims.disturbed import comparisons as _disturbed_comparisons
from gcs_tools.claims.estimated import CASES as ESTIMATED_CASES
from gcs_tools.claims.rotor_loss import CASES as ROTOR_LOSS_CASES

__all__ = ["Claim", "evaluate_claims", "evaluate_comparisons", "CIRCLE_WIND_MASS"]


_CASES: dict[str, Callable[[_Builder, Any], None]] = {
    "paper-1": _case1,
    "paper-1-free": _case1,
    "paper-2a": _case2a,
    "paper-2b": _case2b,
    "paper-2c": _case2c,
    "paper-3": _case3,
    "paper-3-ideal": _case3,
    CIRCLE_WIND_MASS: _circle_wind_mass,
    **DISTURBED_CASES,  # hover-turbulence, circle-motor-degraded (issue 11)
    **ESTIMATED_CASES,  # paper-2a-realistic, circle-gps-loss (issue 11: on the EKF)
    **CURVE_CASES,  # figure8, lissajous, min-snap (issue 26)
    **ROTOR_LOSS_CASES,  # hover-rotor-loss-1..4, circle-rotor-loss (issue 20)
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
    out.extend(_disturbed_comparisons(get))
    return out
