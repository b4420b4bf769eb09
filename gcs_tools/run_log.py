"""A columnar record of one run: one row per control period, named arrays with units in names.

Both runners write it: the in-process runner (``gcs_tools.runners.inprocess``) and, later, the MAVLink
runner from a recorded log. Metrics, claims, plots and the report are functions of a
:class:`RunLog` (plus the scenario), never of the objects that produced it, so both runners give
the same report.

Frames: inertial NED, body FRD; ``q_wxyz`` body -> NED, scalar first.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

# name -> shape of one row (() for scalars). The motor column's width is set per log.
COLUMNS: dict[str, tuple[int, ...]] = {
    "t_s": (),  # simulated time of the control step [s]
    "position_ned_m": (3,),  # x [m]
    "velocity_ned_m_s": (3,),  # v [m/s]
    "q_wxyz": (4,),  # attitude body FRD -> NED
    "omega_frd_rad_s": (3,),  # angular velocity [rad/s]
    "x_desired_ned_m": (3,),  # x_d(t): the time-indexed schedule [m]
    "x_ref_ned_m": (3,),  # the law's reference point (x_d(t_1) for the paper's law) [m]
    "v_desired_ned_m_s": (3,),  # v_1 of eq. (9) or the baseline's velocity reference [m/s]
    "t1_s": (),  # trajectory time of the reference point [s]
    "att_err_rad": (),  # angle of R^T R_d [rad]
    "thrust_n": (),  # realised collective thrust f [N]
    "torque_frd_nm": (3,),  # realised torque tau [N m]
    "motor_speeds_rad_s": (4,),  # commanded rotor speeds [rad/s]; NaN for the ideal wrench
    "tether_tension_n": (),  # tether tension [N]; 0 when slack or off
    "mass_true_kg": (),  # the simulated (true) mass [kg]
}

# Present only when the autopilot flew on its estimator (EST_TYPE 1); the columns above are then
# the truth. NEES: e^T P^-1 e of the estimate's error against the truth (position + velocity: 6
# dof; attitude: 3 dof), NaN when unknown (through the processes: no covariance in the tlog).
OPTIONAL_COLUMNS: dict[str, tuple[int, ...]] = {
    "est_position_ned_m": (3,),  # the estimate of x [m]
    "est_velocity_ned_m_s": (3,),  # the estimate of v [m/s]
    "est_q_wxyz": (4,),  # the estimate of the attitude
    "est_nees_pv": (),  # NEES of position and velocity
    "est_nees_att": (),  # NEES of the attitude
}

METADATA_KEY = "__metadata__"


class RunLogError(ValueError):
    """A run log could not be built or read; the message names what was wrong."""


def _column_shape(name: str, n_motors: int) -> tuple[int, ...]:
    return (n_motors,) if name == "motor_speeds_rad_s" else COLUMNS.get(name, OPTIONAL_COLUMNS.get(name))


def jsonable(value: Any) -> Any:
    """Plain-JSON version of ``value`` (numpy scalars/arrays -> Python, NaN/inf -> None)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


class RunLog:
    """The record of one run.

    Attributes:
        columns: name -> array with ``len(self)`` rows (see :data:`COLUMNS` for names and units).
        metadata: JSON-able dict: ``scenario``, ``controller``, ``control_rate_hz``,
            ``physics_rate_hz``, ``actuator``, ``diverged``, ``diverge_reason``,
            ``realtime_factor`` (simulated/wall, if known), ``source`` and anything else.

    Columns are also attributes: ``log.position_ned_m``.
    """

    def __init__(self, columns: Mapping[str, np.ndarray], metadata: Mapping[str, Any] | None = None):
        missing = [n for n in COLUMNS if n not in columns]
        if missing:
            raise RunLogError(f"run log lacks columns: {', '.join(missing)}")
        unknown = [n for n in columns if n not in COLUMNS and n not in OPTIONAL_COLUMNS]
        if unknown:
            raise RunLogError(f"run log has unknown columns: {', '.join(unknown)}")
        names = list(COLUMNS) + [n for n in OPTIONAL_COLUMNS if n in columns]
        cols = {n: np.asarray(columns[n], dtype=float) for n in names}
        n_rows = cols["t_s"].shape[0] if cols["t_s"].ndim == 1 else -1
        if n_rows < 0:
            raise RunLogError("t_s must be one-dimensional")
        n_motors = cols["motor_speeds_rad_s"].shape[1] if cols["motor_speeds_rad_s"].ndim == 2 else -1
        for name, arr in cols.items():
            want = (n_rows,) + _column_shape(name, max(n_motors, 0))
            if name == "motor_speeds_rad_s" and n_motors < 1:
                raise RunLogError(f"{name}: expected shape (rows, n_motors), got {arr.shape}")
            if arr.shape != want:
                raise RunLogError(f"{name}: expected shape {want}, got {arr.shape}")
        if n_rows > 1 and not np.all(np.diff(cols["t_s"]) > 0):
            raise RunLogError("t_s must be strictly increasing")
        self.columns = cols
        self.metadata: dict[str, Any] = dict(jsonable(dict(metadata or {})))

    def __len__(self) -> int:
        return self.columns["t_s"].shape[0]

    def __getattr__(self, name: str) -> np.ndarray:
        cols = self.__dict__.get("columns")
        if cols is not None and name in cols:
            return cols[name]
        raise AttributeError(name)

    @property
    def n_motors(self) -> int:
        return self.columns["motor_speeds_rad_s"].shape[1]

    @property
    def diverged(self) -> bool:
        return bool(self.metadata.get("diverged", False))

    @property
    def duration_s(self) -> float:
        """Logged time span [s] (0 for fewer than two rows)."""
        t = self.columns["t_s"]
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0

    # --- files -------------------------------------------------------------------------------
    def save_npz(self, path: str | Path) -> Path:
        """Write every column and the metadata (as JSON) to a compressed ``.npz``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = np.array(json.dumps(self.metadata, sort_keys=True))
        with open(path, "wb") as fh:  # a file object keeps numpy from appending '.npz'
            np.savez_compressed(fh, **self.columns, **{METADATA_KEY: meta})
        return path

    @classmethod
    def load_npz(cls, path: str | Path) -> RunLog:
        """Read a log written by :meth:`save_npz`; a bad file raises :class:`RunLogError`."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                cols = {n: data[n] for n in data.files if n != METADATA_KEY}
                meta = json.loads(str(data[METADATA_KEY])) if METADATA_KEY in data.files else {}
        except (OSError, ValueError, KeyError) as exc:
            raise RunLogError(f"{path}: cannot read run log: {exc}") from None
        try:
            return cls(cols, meta)
        except RunLogError as exc:
            raise RunLogError(f"{path}: {exc}") from None

    def csv_header(self) -> list[str]:
        """Flat column names: ``position_ned_m[0]`` ... (one per array element)."""
        names = []
        for name, arr in self.columns.items():
            if arr.ndim == 1:
                names.append(name)
            else:
                names.extend(f"{name}[{i}]" for i in range(arr.shape[1]))
        return names

    def save_csv(self, path: str | Path) -> Path:
        """Write the columns flattened to CSV (metadata as '# key: value' comment lines first)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        flat = np.column_stack([a.reshape(len(self), -1) for a in self.columns.values()]) if len(self) else None
        with open(path, "w", newline="") as fh:
            for key in sorted(self.metadata):
                fh.write(f"# {key}: {json.dumps(self.metadata[key])}\n")
            writer = csv.writer(fh)
            writer.writerow(self.csv_header())
            if flat is not None:
                for row in flat:
                    writer.writerow(repr(float(v)) for v in row)
        return path


class RunLogBuilder:
    """Append-friendly builder: preallocated arrays, grown by doubling, one row per call.

    ``append`` takes every column by keyword (missing vector columns are NaN); call ``build``
    once at the end. ``estimator``: the log has the :data:`OPTIONAL_COLUMNS` too.
    """

    def __init__(
        self, capacity: int = 1024, n_motors: int = 4, metadata: Mapping[str, Any] | None = None,
        estimator: bool = False,
    ):  # fmt: skip
        if n_motors < 1:
            raise RunLogError(f"n_motors must be >= 1, got {n_motors}")
        self.n_motors = int(n_motors)
        self.metadata: dict[str, Any] = dict(metadata or {})
        self._n = 0
        self._cap = max(int(capacity), 1)
        names = list(COLUMNS) + (list(OPTIONAL_COLUMNS) if estimator else [])
        self._cols = {n: np.full((self._cap,) + _column_shape(n, self.n_motors), np.nan) for n in names}

    def __len__(self) -> int:
        return self._n

    def _grow(self) -> None:
        self._cap *= 2
        for name, arr in self._cols.items():
            new = np.full((self._cap,) + arr.shape[1:], np.nan)
            new[: self._n] = arr[: self._n]
            self._cols[name] = new

    def append(self, **row: Any) -> None:
        """Add one row; keys are column names (unknown keys raise, missing ones stay NaN)."""
        if self._n == self._cap:
            self._grow()
        i = self._n
        cols = self._cols
        try:
            for name, value in row.items():
                if value is not None:
                    cols[name][i] = value
        except KeyError as exc:
            raise RunLogError(f"unknown run log column {exc.args[0]!r}") from None
        self._n = i + 1

    def set_column(self, name: str, values: np.ndarray) -> None:
        """Overwrite a whole column for the rows appended so far (e.g. x_d(t) computed at the end)."""
        if name not in self._cols:
            raise RunLogError(f"unknown run log column {name!r}")
        self._cols[name][: self._n] = values

    def column(self, name: str) -> np.ndarray:
        """A view of the filled part of one column."""
        return self._cols[name][: self._n]

    def build(self, **metadata: Any) -> RunLog:
        meta = dict(self.metadata)
        meta.update(metadata)
        return RunLog({n: a[: self._n].copy() for n, a in self._cols.items()}, meta)


def run_title(metadata: Mapping[str, Any]) -> str:
    """'scenario / controller' of a run; a recorded log without a scenario is named by its file,
    one without CTRL_TYPE (``gcs_tools.log_to_runlog`` reads it from the log) says so."""
    scenario = metadata.get("scenario")
    if scenario is None:
        tlog = metadata.get("tlog")
        scenario = f"recorded {Path(tlog).name}" if tlog else "unnamed run"
    return f"{scenario} / {metadata.get('controller', 'controller unknown (no CTRL_TYPE in the log)')}"
