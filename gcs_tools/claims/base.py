"""What a claim is, how one is judged and built: :class:`Claim`, the per-run builder, the
comparison between two controllers' numbers."""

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


def _target(
    b: _Builder, id: str, text: str, key: str, limit: float | None, unit: str, fig: str = "beyond the paper"
) -> None:
    """A target beyond the paper: metric ``key`` below ``limit`` (None: a target with no limit
    given, which does not hold), said with the measured value when missed."""
    m = b.m

    def missed() -> str:
        return f"measured {_fmt(m[key], unit)}; target < {_fmt(limit, unit)}"

    ok = (lambda v: False) if limit is None else _lt(limit)
    b.add(id, fig, f"target: {text}", f"< {_fmt(limit, unit)}", m[key], unit, ok, missed)


def _between(lo: float, hi: float) -> Callable[[float | None], bool]:
    return lambda v: v is not None and lo <= v <= hi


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


def adaptive_vs_others(get: Callable, scenario: str, figure: str, metrics) -> list[Claim]:
    """paper-adaptive against paper, Lee and PID on ``scenario``: for each (metric key, what it
    is, unit) of ``metrics``, the claim that it is smaller with paper-adaptive. ``get((scenario,
    controller))``: that run's metrics, or None if it was not flown."""
    out: list[Claim] = []
    ada = get((scenario, "paper-adaptive"))
    for other in ("paper", "lee", "pid"):
        o = get((scenario, other))
        if ada is None or o is None:
            continue
        dv = (bool(ada["diverged"]), bool(o["diverged"]))
        for key, what, unit in metrics:
            out.append(
                _cmp(
                    f"{scenario}.cmp.{key}_{other}",
                    figure,
                    scenario,
                    f"paper-adaptive vs {other}",
                    f"{what} is smaller with paper-adaptive than with {other}",
                    ada[key],
                    o[key],
                    unit,
                    "paper-adaptive",
                    other,
                    none_is_inf=False,
                    diverged=dv,
                )  # fmt: skip
            )
    return out
