"""Figures in the style of the paper's Figures 4-11 (PNG, matplotlib's Agg canvas, no pyplot).

- position: x, y, z (solid) against x_d(t) (dotted)          (Figs. 5, 7a, 8a, 9a, 10a, 11a)
- velocity: |v| and d|v|/dt                                  (Figs. 6, 7b, 8b, 9b)
- attitude error: angle of R^T R_d                            (Figs. 4, 7c, 8c, 9c, 10c, 11c)
- position error |x - x_d(t)| and its components (hold case)  (Figs. 10b, 11b)

Only the object API is used (``Figure`` + ``FigureCanvasAgg``), so no global backend or state is
touched and figures can be drawn from any thread.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from gcs_tools.run_log import RunLog, run_title

AXES = ("x (north)", "y (east)", "z (down)")
DPI = 110


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI)
    return path


def _title(run_log: RunLog, what: str) -> str:
    meta = run_log.metadata
    actuator = meta.get("actuator")
    suffix = " [idealised actuator]" if actuator == "ideal-wrench" else ""
    return f"{run_title(meta)}: {what}{suffix}"


def speed_and_derivative(run_log: RunLog) -> tuple[np.ndarray, np.ndarray]:
    """|v| [m/s] and d|v|/dt [m/s^2] (central differences over the logged times)."""
    speed = np.linalg.norm(run_log.velocity_ned_m_s, axis=1)
    if len(speed) < 2:
        return speed, np.zeros_like(speed)
    return speed, np.gradient(speed, run_log.t_s)


def plot_position(run_log: RunLog, path: str | Path) -> Path:
    """x, y, z [m] (solid) and x_d(t) (dotted) against t [s]."""
    fig = Figure(figsize=(7, 6))
    axs = fig.subplots(3, 1, sharex=True)
    t = run_log.t_s
    for i, ax in enumerate(axs):
        ax.plot(t, run_log.position_ned_m[:, i], "-", lw=1.2, label="x")
        ax.plot(t, run_log.x_desired_ned_m[:, i], ":", lw=1.5, color="k", label="x_d(t)")
        ax.set_ylabel(f"{AXES[i]} [m]")
        ax.grid(True, alpha=0.3)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(_title(run_log, "position (x solid, x_d dotted)"), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_velocity(run_log: RunLog, path: str | Path, speed_target_mps: float | None = None) -> Path:
    """|v| [m/s] (with r*w dashed, if given) and d|v|/dt [m/s^2] against t [s]."""
    fig = Figure(figsize=(7, 5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t = run_log.t_s
    speed, accel = speed_and_derivative(run_log)
    ax1.plot(t, speed, "-", lw=1.2, label="|v|")
    if speed_target_mps:
        ax1.axhline(speed_target_mps, ls=":", color="k", lw=1.5, label="r w")
    ax1.set_ylabel("|v| [m/s]")
    ax1.legend(loc="lower right", fontsize=8)
    ax2.plot(t, accel, "-", lw=1.0, color="tab:red")
    ax2.set_ylabel("d|v|/dt [m/s^2]")
    ax2.set_xlabel("t [s]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    ax1.set_title(_title(run_log, "speed and its derivative"), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_attitude_error(run_log: RunLog, path: str | Path) -> Path:
    """Attitude error angle of R^T R_d [rad] against t [s]."""
    fig = Figure(figsize=(7, 3.2))
    ax = fig.subplots()
    ax.plot(run_log.t_s, run_log.att_err_rad, "-", lw=1.2)
    ax.set_ylabel("attitude error [rad]")
    ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)
    ax.set_title(_title(run_log, "attitude error"), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_position_error(run_log: RunLog, path: str | Path) -> Path:
    """x - x_d(t) per axis and |x - x_d(t)| [m] against t [s]."""
    fig = Figure(figsize=(7, 3.6))
    ax = fig.subplots()
    err = run_log.position_ned_m - run_log.x_desired_ned_m
    for i in range(3):
        ax.plot(run_log.t_s, err[:, i], "-", lw=1.0, label=AXES[i])
    ax.plot(run_log.t_s, np.linalg.norm(err, axis=1), "-", lw=1.5, color="k", label="|x - x_d|")
    ax.set_ylabel("position error [m]")
    ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(_title(run_log, "position error"), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_run(run_log: RunLog, scenario, out_dir: str | Path) -> dict[str, Path]:
    """The figures of one run into ``out_dir``; returns {figure name: path}."""
    out_dir = Path(out_dir)
    traj = getattr(scenario, "trajectory", None)
    target = None
    if traj is not None and traj.type == "circle":
        target = abs(traj.radius_m * traj.omega_rad_s)
    paths = {
        "position": plot_position(run_log, out_dir / "position.png"),
        "velocity": plot_velocity(run_log, out_dir / "velocity.png", target),
        "attitude_error": plot_attitude_error(run_log, out_dir / "attitude_error.png"),
    }
    if traj is None or traj.type == "hold":
        paths["position_error"] = plot_position_error(run_log, out_dir / "position_error.png")
    return paths


def plot_comparison(
    logs: Mapping[str, RunLog], path: str | Path, signals: Sequence[str] = ("att_err", "z", "speed"), title: str = ""
) -> Path:
    """One column per controller (as Figs. 4-6 and 10-11 put them side by side), one row per signal.

    ``signals``: any of 'att_err', 'x', 'y', 'z' (against x_d dotted), 'speed', 'pos_err'.
    """
    names = list(logs)
    fig = Figure(figsize=(3.2 * max(len(names), 1), 2.3 * len(signals)))
    axs = np.atleast_2d(fig.subplots(len(signals), max(len(names), 1), sharex="col", squeeze=False))
    for j, name in enumerate(names):
        log = logs[name]
        t = log.t_s
        for i, sig in enumerate(signals):
            ax = axs[i, j]
            if sig == "att_err":
                ax.plot(t, log.att_err_rad, lw=1.0)
                ylabel = "att. error [rad]"
            elif sig in ("x", "y", "z"):
                k = "xyz".index(sig)
                ax.plot(t, log.position_ned_m[:, k], "-", lw=1.0)
                ax.plot(t, log.x_desired_ned_m[:, k], ":", color="k", lw=1.3)
                ylabel = f"{sig} [m]"
            elif sig == "speed":
                ax.plot(t, np.linalg.norm(log.velocity_ned_m_s, axis=1), lw=1.0)
                ylabel = "|v| [m/s]"
            elif sig == "pos_err":
                ax.plot(t, np.linalg.norm(log.position_ned_m - log.x_desired_ned_m, axis=1), lw=1.0)
                ylabel = "|x - x_d| [m]"
            else:
                raise ValueError(f"unknown signal {sig!r}")
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(ylabel)
            if i == 0:
                ax.set_title(name, fontsize=10)
            if i == len(signals) - 1:
                ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, path)
