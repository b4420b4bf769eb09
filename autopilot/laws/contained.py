"""Failure containment for a plugin controller (a user's code the project has not read).

:class:`ContainedController` calls the plugin and accepts its output only when it is a
finite :class:`~autopilot.laws.types.ControlOutput` returned within the control period. The
first fault (an exception, a non-finite wrench or a malformed output, :data:`OVERRUN_LIMIT` control periods
in a row each taking longer than the period, or an exception from a hook) latches:

* that period flies the last good output again (hold; the fallback's when there is none yet);
* every later period flies the fallback controller (a built-in, ``paper`` by default), which
  the autopilot core uses to land as a failsafe does (``autopilot.core``);
* :attr:`fault` says what happened with the exception's class name only (its text is the
  user's, and may be long or hostile to a ground station's display).

Time: the duration of a call needs a clock, which pure code does not read: the caller injects
one (``clock()`` -> seconds; the processes pass ``time.perf_counter``). Without a clock overruns
are not checked. A call that never returns cannot be interrupted from the same thread: the
overrun is seen when it returns (docs/plugins.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from autopilot.laws.controllers.base import Controller
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ControlOutput, VehicleState

OVERRUN_LIMIT = 3  # periods in a row over dt_s: one late call on a loaded machine is not a fault


def _checked(out) -> tuple[ControlOutput | None, str | None]:
    """(``out`` as float64 arrays of the right shapes, None), or (None, why it cannot be flown).
    The wrench must be finite; the plotted fields must have their shapes (NaN allowed there)."""
    if not isinstance(out, ControlOutput):
        return None, f"returned {type(out).__name__}, not ControlOutput"
    try:
        fields = (
            float(out.thrust_n),
            np.asarray(out.torque_frd_nm, dtype=np.float64),
            np.asarray(out.R_desired, dtype=np.float64),
            float(out.att_err_rad),
            np.asarray(out.v_desired_ned_m_s, dtype=np.float64),
            np.asarray(out.x_ref_ned_m, dtype=np.float64),
            float(out.t1_s),
        )
    except (TypeError, ValueError):
        return None, "returned a non-numeric ControlOutput"
    shapes = tuple(np.shape(f) for f in fields)
    if shapes != ((), (3,), (3, 3), (), (3,), (3,), ()):
        return None, "returned a ControlOutput of wrong shapes"
    if not (math.isfinite(fields[0]) and np.isfinite(fields[1]).all()):
        return None, "returned NaN"
    return ControlOutput(*fields), None


class ContainedController(Controller):
    """The plugin ``inner`` behind a fault latch, ``fallback`` after it (module docstring)."""

    def __init__(self, inner: Controller, fallback: Controller, clock: Callable[[], float] | None = None):
        self.inner = inner
        self.fallback = fallback
        self.clock = clock
        self.name = inner.name
        self.ctrl_type = inner.ctrl_type
        self.model = inner.model
        self.dt_s = inner.dt_s
        self.fault: str | None = None  # what happened, once latched
        self.fault_reported = False  # the core has said it (STATUSTEXT) and commanded the landing
        self._last_good: ControlOutput | None = None
        self._late = 0  # calls in a row longer than dt_s

    def __getattr__(self, name):  # the plugin's gains etc. for whoever reads them (plots, tests)
        inner = self.__dict__.get("inner")
        if inner is None:
            raise AttributeError(name)
        return getattr(inner, name)

    @property
    def flying(self) -> Controller:
        """The controller that flies now."""
        return self.fallback if self.fault else self.inner

    def _latch(self, why: str) -> None:
        if self.fault is None:
            self.fault = why
            self.fallback.reset()

    def _guard(self, fn, *args) -> None:
        if self.fault is None:
            try:
                fn(*args)
            except Exception as exc:  # the user's code: anything may come out
                self._latch(f"raised {type(exc).__name__}")

    def configure(self, params: Mapping[str, float]) -> None:
        """The first exception of the plugin's ``configure`` refuses the PARAM_SET that caused it
        (ValueError naming its class; the core rolls the value back) and latches a fault, so that
        the rollback's own call does not raise again and the plugin flies no more."""
        self.fallback.configure(params)
        if self.fault is not None:
            return
        try:
            self.inner.configure(params)
        except Exception as exc:  # the user's code: anything may come out
            self._latch(f"raised {type(exc).__name__} in configure")
            raise ValueError(f"controller {self.name}: configure raised {type(exc).__name__}") from None

    def reset(self) -> None:
        self.fallback.reset()
        self._guard(self.inner.reset)
        self._last_good = None
        self._late = 0

    def observe_realised_wrench(self, thrust_n: float, torque_frd_nm) -> None:
        if self.inner.wants_realised_wrench():
            self._guard(self.inner.observe_realised_wrench, thrust_n, torque_frd_nm)

    def set_actuator_can_push(self, can_push: bool) -> None:
        self.fallback.set_actuator_can_push(can_push)
        self._guard(self.inner.set_actuator_can_push, can_push)

    def wants_realised_wrench(self) -> bool:  # an instance's answer: the stack asks the instance
        return True

    def update(self, state: VehicleState, trajectory: Trajectory) -> ControlOutput:
        if self.fault is not None:
            return self.fallback.update(state, trajectory)
        clock = self.clock
        t0 = clock() if clock is not None else 0.0
        try:
            raw = self.inner.update(state, trajectory)
        except Exception as exc:  # the user's code: anything may come out
            return self._hold(f"raised {type(exc).__name__}", state, trajectory)
        out, why = _checked(raw)
        if out is None:
            return self._hold(why or "returned nothing", state, trajectory)
        if clock is not None:
            self._late = self._late + 1 if clock() - t0 > self.dt_s else 0
            if self._late >= OVERRUN_LIMIT:
                why = f"took longer than the control period {OVERRUN_LIMIT} times in a row"
                return self._hold(why, state, trajectory)
        self._last_good = out
        return out

    def _hold(self, why: str, state: VehicleState, trajectory: Trajectory) -> ControlOutput:
        self._latch(why)
        held = self._last_good
        return held if held is not None else self.fallback.update(state, trajectory)
