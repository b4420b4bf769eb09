"""``SitlEnv``: a Gymnasium environment on the real autopilot and the real simulator session,
stepped in lockstep in this process (docs/gym.md).

Each control period is one HIL exchange as in ``gcs_tools.runners.inprocess``: the session's
measurement goes through the in-memory HIL transport (the wire's float32 rounding) into
``autopilot.core.Autopilot``, whose reply drives the plant. One environment step is
``decimation`` control periods with the action held.

Action levels (a Box in [-1, 1], scaled here; the scales are the module constants):

* ``setpoint`` (4): live SET_POSITION_TARGET_LOCAL_NED into the autopilot's offboard path:
  position ``x_d(t) + SETPOINT_RANGE_M a[0:3]`` [m, NED], velocity ``v_d(t)`` (the task's
  feed-forward) [m/s], yaw ``psi_d + pi a[3]`` [rad]; the autopilot's controller flies it.
* ``rates`` (4): SET_ATTITUDE_TARGET with body rates: normalised collective thrust
  ``(a[0] + 1) / 2`` in [0, 1] (MPC_THR_HOVER = 0.6 hovers at the assumed mass) and body rates
  ``RATES_MAX_RAD_S a[1:4]`` [rad/s, FRD], flown by the controller's rate loop and allocation.
* ``motors`` (n_motors): rotor speeds ``min + (a + 1) / 2 (max - min)`` [rad/s] of the vehicle
  file, straight to the simulator; the autopilot only estimates (disarmed).

Observation (float32, 16): position x [m, NED], velocity v [m/s, NED], attitude quaternion
[w, x, y, z] body FRD -> NED, body rates [rad/s, FRD], tracking error x - x_d(t) [m, NED]; on
the truth (``estimator='truth'``) or on the autopilot's EKF estimate (``estimator='ekf'``,
EST_TYPE 1, realistic sensors; the error then uses the estimated position).

Reward per step: ``-|x - x_d(t)| - 0.05 |omega|`` on the truth, and ``-10`` more on termination.
Terminated: the vehicle leaves the box (``|x - x_d(t)| > box_m``), tilts past 90 deg, goes
below the ground plane (z > 0), the physics diverges, or (setpoint / rates) the autopilot
stops flying (a failsafe, the failure detector). Truncated: ``episode_s`` of simulated time.

``reset(seed=...)`` draws the randomisation (sweep-file ``random:`` grammar, ``tasks.py``),
builds the scenario, a new simulator ``Session`` and a new ``Autopilot`` (pure objects, ~1 ms:
no process, socket or compilation), takes off as the ground station does (OFFBOARD, arm) and
returns the first observation.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from autopilot.core import Autopilot
from autopilot.laws.controllers import plugins
from autopilot.laws.controllers.registry import ctrl_type_of
from autopilot.laws.model import VehicleModel
from autopilot.mavlink.attitude_target import IGNORE_ATTITUDE, AttitudeFields, decode_attitude_target
from autopilot.mavlink.position_target import (
    FRAME_LOCAL_NED,
    IGNORE_AX,
    IGNORE_AY,
    IGNORE_AZ,
    IGNORE_YAW_RATE,
    SetpointFields,
    decode_setpoint,
)
from autopilot.param_table import all_param_specs
from autopilot.vehicle.decisions import Mode
from gcs_tools.estimator_match import estimator_params
from gcs_tools.gym_env.tasks import RANDOMIZE, TASKS
from gcs_tools.runners.inprocess import InMemoryHil, preroll
from gcs_tools.runners.plan import SCENARIO_PARAMS, build_trajectory
from gcs_tools.sweep.expand import draw, read_scenario_data
from gcs_tools.sweep.keys import apply_values
from simulator.scenario import EST_TYPES, scenario_from_mapping, scenario_path
from simulator.session import create_session
from sitl_common.geodesy import DEFAULT_HOME
from sitl_common.hil import LAYOUT_ROTOR_SPEEDS
from sitl_common.params import ParamStore
from sitl_common.vehicle_config import DEFAULT_VEHICLE, load_vehicle

ACTIONS = ("setpoint", "rates", "motors")
SETPOINT_RANGE_M = 2.0  # setpoint level: the position offset a = +-1 asks for [m]
RATES_MAX_RAD_S = 3.0  # rates level: the body rate a = +-1 asks for [rad/s]
CRASH_PENALTY = 10.0
EKF_PREROLL_S = 5.0  # estimator='ekf': the EKF aligns at rest before the take-off
OBS_SIZE = 16
_SETPOINT_MASK = IGNORE_AX | IGNORE_AY | IGNORE_AZ | IGNORE_YAW_RATE  # position + velocity + yaw


class SitlEnv(gym.Env):
    """See the module docstring.

    Args:
        task: 'hover' or 'circle' (``tasks.TASKS``), or a scenario name / YAML file (any
            trajectory: figure8, lissajous, ...; its randomisation then is ``randomize`` only).
        action: 'setpoint', 'rates' or 'motors'.
        estimator: 'truth' or 'ekf'.
        controller: the autopilot's controller (a name, a plugin's, or ``package.module:Class``).
        randomize: {sweep key: {uniform|normal|loguniform|choice: args}}; None: the task's default.
        episode_s: simulated time of an episode [s] (truncation).
        decimation: control periods per environment step (250 Hz / 5 = 50 Hz steps).
        box_m: termination distance from x_d(t) [m].
    """

    metadata = {"render_modes": []}

    def __init__(self, task: str = "hover", action: str = "setpoint", estimator: str = "truth",
                 controller: str = "paper", randomize: dict | None = None, episode_s: float = 5.0,
                 decimation: int = 5, box_m: float = 5.0, control_rate_hz: float = 250.0,
                 physics_rate_hz: float = 1000.0, vehicle: str | Path | None = None):  # fmt: skip
        if action not in ACTIONS:
            raise ValueError(f"action must be one of {', '.join(ACTIONS)}, got {action!r}")
        if estimator not in ("truth", "ekf"):
            raise ValueError(f"estimator must be 'truth' or 'ekf', got {estimator!r}")
        if not (decimation >= 1 and episode_s > 0 and box_m > 0):
            raise ValueError("decimation >= 1, episode_s > 0 and box_m > 0 are needed")
        self.action_level, self.estimator, self.controller = action, estimator, plugins.resolve(controller)
        self.episode_s, self.decimation, self.box_m = float(episode_s), int(decimation), float(box_m)
        self.control_rate_hz, self.physics_rate_hz = float(control_rate_hz), float(physics_rate_hz)
        self.vehicle = load_vehicle(DEFAULT_VEHICLE if vehicle is None else vehicle)
        if task in TASKS:
            base, default_random = TASKS[task], RANDOMIZE[task]
        else:
            base, default_random = read_scenario_data(str(scenario_path(task))), {}
        # the scenario lasts the episode (at most the loader's 3600 s; x_d(t) holds its end after it)
        self.base = dict(base, duration_s=min(max(float(base.get("duration_s", 0)), self.episode_s + 1.0), 3600.0))
        if estimator == "ekf":
            self.base.update(
                estimator="ekf",
                preroll_s=EKF_PREROLL_S,
                sensors=self.base.get("sensors", {"base": "realistic", "seed": 1}),
            )
        self.randomize = dict(default_random if randomize is None else randomize)
        if estimator == "ekf" and randomize is None:  # the pre-roll holds the vehicle at rest: it starts at rest
            self.randomize = {k: v for k, v in self.randomize.items() if not k.startswith("initial.velocity")}
        self.name = str(base.get("name", task))
        self._specs = all_param_specs()  # once: a reset builds its store from them
        n_act = self.vehicle.airframe.n_motors if action == "motors" else 4
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)
        m = self.vehicle.motor
        self._speed_lo, self._speed_hi = float(m.min_speed_rad_s), float(m.max_speed_rad_s)
        self.session = self.ap = None

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        values = {k: draw(*next(iter(d.items())), rng) for k, d in sorted(self.randomize.items())}
        data, params = apply_values(self.base, values)
        data["sensors"] = dict(data.get("sensors") or {})
        if self.estimator == "ekf":  # each episode's sensor noise drawn too, from the same generator
            data["sensors"]["seed"] = int(rng.integers(1, 10_000_000))
        elif not data["sensors"]:
            data.pop("sensors")
        self.scenario = scenario_from_mapping(data, f"{self.name} (randomised)")
        self.trajectory = build_trajectory(self.scenario)
        store = ParamStore(self._specs, {
            "CTRL_TYPE": ctrl_type_of(self.controller), **SCENARIO_PARAMS, **estimator_params(self.scenario),
            "EST_TYPE": EST_TYPES[self.scenario.estimator], **params,
        })  # fmt: skip
        self.ap = Autopilot(VehicleModel.from_config(self.vehicle), store, rate_hz=self.control_rate_hz,
                            output_kind="motors", warm_up=False, home_alt_amsl_m=DEFAULT_HOME[2])  # fmt: skip
        self.session = create_session(self.vehicle, self.scenario, rate_hz=self.control_rate_hz,
                                      physics_rate_hz=self.physics_rate_hz)  # fmt: skip
        self.hil = InMemoryHil(estimating=self.ap.estimating)
        self._take_off()
        self._held_action = np.zeros(self.action_space.shape, np.float32)
        self._exchange(self._held_action)
        return self._observation(), self._info(values)

    def _take_off(self) -> None:
        """As ``gcs_tools.runners.inprocess.take_off_into_scenario``, with a live source instead of an
        upload: pre-roll (the EKF aligns), the first exchange, the source, OFFBOARD, arm."""
        ap, session = self.ap, self.session
        ap.commander.set_sim_link(True)
        preroll(session, ap, self.hil)
        self.t0_s = session.hold_end_s
        t_us, state, acc = self.hil.state(session.measure())
        ap.hil_sensor(t_us, state, t_us * 1e-6, acc, self.hil.decoder)
        if self.action_level != "motors":
            now = ap.now_s
            self._send(np.zeros(self.action_space.shape, np.float32), now)
            for decision in (
                ap.commander.set_mode(now, now, ap.state, Mode.OFFBOARD),
                ap.commander.arm(now, now, ap.state),
            ):
                if not decision.accepted:
                    raise RuntimeError(f"the autopilot refused the take-off: {decision.reason}")
        ap.commander.pop_events()
        session.set_paused(False)

    def _send(self, a: np.ndarray, now_s: float) -> None:
        """The action as the autopilot receives it (setpoint / rates levels)."""
        cmd = self.ap.commander
        if self.action_level == "setpoint":
            ref = self.trajectory.sample(now_s - self.t0_s)
            p = ref.position_ned_m + SETPOINT_RANGE_M * a[:3].astype(float)
            v = ref.velocity_ned_m_s
            yaw = math.remainder(ref.yaw_rad + math.pi * float(a[3]), 2 * math.pi)
            f = SetpointFields(0, FRAME_LOCAL_NED, _SETPOINT_MASK, *map(float, p), *map(float, v), yaw=yaw)
            d = cmd.on_setpoint(decode_setpoint(f), now_s, now_s, self.ap.state)  # as the MAVLink side decodes it
        else:
            w = RATES_MAX_RAD_S * a[1:4].astype(float)
            f = AttitudeFields(IGNORE_ATTITUDE, body_roll_rate=w[0], body_pitch_rate=w[1], body_yaw_rate=w[2],
                               thrust=float(np.clip((a[0] + 1.0) / 2.0, 0.0, 1.0)))  # fmt: skip
            d = cmd.on_attitude_target(decode_attitude_target(f), now_s, now_s, self.ap.state)
        if not d.accepted:  # cannot happen for actions in the Box: a bug here, not the agent's
            raise RuntimeError(f"the autopilot refused the action: {d.reason}")

    def _exchange(self, a: np.ndarray) -> None:
        """One HIL exchange at the session's time: measurement in, the reply computed."""
        self.meas = self.session.measure()
        t_us, state, acc = self.hil.state(self.meas)
        self.t_us, self.truth = t_us, state
        if self.action_level != "motors":
            self._send(a, t_us * 1e-6)
        self.ap.hil_sensor(t_us, state, t_us * 1e-6, acc, self.hil.decoder)
        if self.action_level == "motors":
            speeds = self._speed_lo + (a.astype(float) + 1.0) / 2.0 * (self._speed_hi - self._speed_lo)
            self._controls, self._layout = tuple(speeds.tolist()), LAYOUT_ROTOR_SPEEDS
        else:
            reply = self.hil.reply(t_us, self.ap.controls, self.ap.actuator_flags, self.ap.commander.armed)
            self._controls, self._layout = reply.controls, reply.layout

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        diverged = False
        for _ in range(self.decimation):
            self.session.apply_actuators(self._controls, self._layout)
            self.session.advance()
            if self.session.paused:  # the physics diverged (the session froze itself)
                diverged = True
                break
            self._exchange(a)
            if self.truth is None:
                diverged = True
                break
        obs = self._observation()
        t = self.t_us * 1e-6 - self.t0_s
        why = "physics diverged" if diverged or self.truth is None else self._why_terminated(t)
        err = float(np.linalg.norm(self._error(self.truth, t))) if self.truth is not None else self.box_m
        w = float(np.linalg.norm(self.truth.omega_frd_rad_s)) if self.truth is not None else 0.0
        reward = -err - 0.05 * w - (CRASH_PENALTY if why else 0.0)
        truncated = why is None and t >= self.episode_s - 1e-9
        info = {"t_s": t, "terminated_because": why, "error_m": err}
        return obs, float(reward), why is not None, bool(truncated), info

    # ------------------------------------------------------------------ observation
    def _error(self, st, t_s: float) -> np.ndarray:
        return st.position_ned_m - self.trajectory.sample(t_s).position_ned_m

    def _why_terminated(self, t_s: float) -> str | None:
        st = self.truth
        if float(np.linalg.norm(self._error(st, t_s))) > self.box_m:
            return f"left the {self.box_m:g} m box"
        if st.R[2, 2] < 0.0:
            return "tilted past 90 deg"
        if st.position_ned_m[2] > 0.0:
            return "below the ground plane"
        if self.action_level != "motors" and self.ap.command is None:
            return "the autopilot stopped flying"
        return None

    def _observation(self) -> np.ndarray:
        st = self.truth
        if self.estimator == "ekf" and self.ap.state is not None:
            st = self.ap.state
        if st is None:
            return np.zeros(OBS_SIZE, np.float32)
        t = self.t_us * 1e-6 - self.t0_s
        parts = (st.position_ned_m, st.velocity_ned_m_s, st.q_wxyz, st.omega_frd_rad_s, self._error(st, t))
        return np.concatenate(parts).astype(np.float32)

    def _info(self, values: dict) -> dict:
        return {"t_s": self.t_us * 1e-6 - self.t0_s, "randomized": values}
