"""Figures in the style of the paper's Figures 4-11 (PNG, matplotlib's Agg canvas, no pyplot).

- position: x, y, z (solid) against x_d(t) (dotted)          (Figs. 5, 7a, 8a, 9a, 10a, 11a)
- top-down path: x (north) against y (east), x_d(t) and the reference circle
- velocity: |v| and d|v|/dt                                  (Figs. 6, 7b, 8b, 9b)
- attitude error: angle of R^T R_d                            (Figs. 4, 7c, 8c, 9c, 10c, 11c)
- position error |x - x_d(t)| and its components (hold case)  (Figs. 10b, 11b)
- actuation: thrust, tilt, rotor speeds, tether tension       (:mod:`gcs_tools.plots_actuation`)
- several controllers on one scenario overlaid: :func:`plot_overlay`

Every time plot marks the run's events (a dashed vertical line and a label: the scenario's
events, or, for a log without a scenario, the changes of the true mass it recorded). Axes show
plain numbers (no offset such as ``1e-6+3.46923``) over at least a minimum span, so a hover
does not magnify micrometre noise. The ``figure_*`` functions build a :class:`Figure`;
``plot_*`` save it.

Only the object API is used (``Figure`` + ``FigureCanvasAgg``), so no global backend or state is
touched and figures can be drawn from any thread.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from gcs_tools.plots_actuation import figure_actuation
from gcs_tools.run_log import RunLog, run_title

AXES = ("x (north)", "y (east)", "z (down)")
DPI = 110
EVENT_GID = "event"  # gid of the event lines and labels (tests find them by it)
EVENT_COLOR = "tab:purple"
# Smallest span shown on a value axis, by unit: a hover's millimetre wobble stays a flat line.
MIN_SPAN = {"m": 0.1, "m/s": 0.1, "m/s^2": 0.2, "rad": 0.02}
MASS_CHANGE_KG = 1e-6  # smaller steps of the logged true mass are float noise, not events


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


def readable_axes(ax, min_span: float | None = None, axis: str = "y") -> None:
    """Plain tick labels (no offset, no scientific multiplier) and, with ``min_span``, a value
    axis at least that wide around the data's middle."""
    for a in (ax.xaxis, ax.yaxis):
        formatter = ScalarFormatter(useOffset=False)
        formatter.set_scientific(False)
        a.set_major_formatter(formatter)
    if min_span is None:
        return
    get, set_ = (ax.get_ylim, ax.set_ylim) if axis == "y" else (ax.get_xlim, ax.set_xlim)
    lo, hi = get()
    if np.isfinite(lo) and np.isfinite(hi) and hi - lo < min_span:
        mid = 0.5 * (lo + hi)
        set_(mid - 0.5 * min_span, mid + 0.5 * min_span)


# --- events -------------------------------------------------------------------------------------


def event_label(event) -> str:
    """What an event changes, in words with units (every kind: mass, drag, wind, tether, SIM_* sets,
    failures, gusts)."""
    parts = []
    if event.mass_kg is not None:
        parts.append(f"mass {event.mass_kg:g} kg")
    if event.drag is not None:
        mu1, mu2 = event.drag
        parts.append("drag off" if mu1 == 0.0 and mu2 == 0.0 else f"drag mu1 {mu1:g}, mu2 {mu2:g}")
    if event.wind_ned_m_s is not None:
        parts.append("wind [" + ", ".join(f"{w:g}" for w in event.wind_ned_m_s) + "] m/s")
    if event.tether is not None:
        parts.append("tether off" if event.tether == "off" else f"tether {event.tether.length_m:g} m")
    for name, value in event.set or ():
        parts.append(f"{name} = {value:g}")
    if event.failure is not None:
        from sitl_common.failures import describe

        parts.append(f"failure: {describe(*event.failure)}")
    if event.gust is not None:
        amp = ", ".join(f"{a:g}" for a in event.gust.amplitude_ned_m_s)
        parts.append(f"gust [{amp}] m/s over {event.gust.duration_s:g} s")
    return ", ".join(parts) or "event"


def run_events(run_log: RunLog, scenario=None) -> list[tuple[float, str]]:
    """(t [s], label) of the events inside the logged time span: the scenario's, else the steps
    of the logged true mass (a hand-recorded log knows no scenario)."""
    t = run_log.t_s
    if len(t) == 0:
        return []
    t0, t1 = float(t[0]), float(t[-1])
    events = tuple(getattr(scenario, "events", ()) or ())
    if scenario is not None:
        return [(float(e.t_s), event_label(e)) for e in events if t0 <= e.t_s <= t1]
    out = []
    mass = run_log.mass_true_kg
    ok = np.flatnonzero(np.isfinite(mass))
    for prev, cur in zip(ok[:-1], ok[1:]):
        if abs(mass[cur] - mass[prev]) > MASS_CHANGE_KG:
            out.append((float(t[cur]), f"mass {mass[cur]:g} kg"))
    return out


def mark_events(ax, events: Sequence[tuple[float, str]], labels: bool = True) -> None:
    """A dashed vertical line at each event; with ``labels`` its text at the top of the axes."""
    for t, label in events:
        ax.axvline(t, ls="--", lw=0.9, color=EVENT_COLOR, gid=EVENT_GID)
        if labels:
            ax.annotate(
                label,
                xy=(t, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(2, -2),
                textcoords="offset points",
                va="top",
                ha="left",
                fontsize=7,
                color=EVENT_COLOR,
                gid=EVENT_GID,
                bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1.0},  # readable over a curve
            )


# --- one run ------------------------------------------------------------------------------------


def speed_and_derivative(run_log: RunLog) -> tuple[np.ndarray, np.ndarray]:
    """|v| [m/s] and d|v|/dt [m/s^2] (central differences over the logged times)."""
    speed = np.linalg.norm(run_log.velocity_ned_m_s, axis=1)
    if len(speed) < 2:
        return speed, np.zeros_like(speed)
    return speed, np.gradient(speed, run_log.t_s)


def figure_position(run_log: RunLog, events=()) -> Figure:
    """x, y, z [m] (solid) and x_d(t) (dotted) against t [s]."""
    fig = Figure(figsize=(7, 6))
    axs = fig.subplots(3, 1, sharex=True)
    t = run_log.t_s
    for i, ax in enumerate(axs):
        ax.plot(t, run_log.position_ned_m[:, i], "-", lw=1.2, label="x")
        ax.plot(t, run_log.x_desired_ned_m[:, i], ":", lw=1.5, color="k", label="x_d(t)")
        ax.set_ylabel(f"{AXES[i]} [m]")
        ax.grid(True, alpha=0.3)
        readable_axes(ax, MIN_SPAN["m"])
        mark_events(ax, events, labels=i == 0)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(_title(run_log, "position (x solid, x_d dotted)"), fontsize=10)
    fig.tight_layout()
    return fig


def figure_xy(run_log: RunLog, scenario=None, events=()) -> Figure:
    """Top-down path: x (north, up) against y (east, right) [m], x_d(t) dotted, the scenario's
    reference circle dashed, the start, the end and the vehicle's position at each event."""
    fig = Figure(figsize=(6, 6))
    ax = fig.subplots()
    x, xd = run_log.position_ned_m, run_log.x_desired_ned_m
    traj = getattr(scenario, "trajectory", None)
    if traj is not None and traj.type == "circle":
        phi = np.linspace(0.0, 2.0 * np.pi, 361)
        c, r = np.asarray(traj.center_ned_m, dtype=float), float(traj.radius_m)
        ax.plot(c[1] + r * np.sin(phi), c[0] + r * np.cos(phi), "--", lw=1.0, color="0.6", label=f"circle r = {r:g} m")
    elif traj is not None and traj.type == "hold":
        p = np.asarray(traj.position_ned_m, dtype=float)
        ax.plot([p[1]], [p[0]], "+", ms=12, color="0.4", label="hold point")
    elif traj is not None:
        from gcs_tools.runners.plan import build_trajectory

        p = build_trajectory(scenario).position_ned_m
        ax.plot(p[:, 1], p[:, 0], "--", lw=1.0, color="0.6", label=f"path ({traj.type})")
    ax.plot(xd[:, 1], xd[:, 0], ":", lw=1.5, color="k", label="x_d(t)")
    ax.plot(x[:, 1], x[:, 0], "-", lw=1.2, label="x")
    if len(x):
        ax.plot([x[0, 1]], [x[0, 0]], "o", ms=5, color="tab:green", label="start")
        ax.plot([x[-1, 1]], [x[-1, 0]], "s", ms=5, color="tab:red", label="end")
    t = run_log.t_s
    for te, label in events:
        i = int(np.clip(np.searchsorted(t, te), 0, len(t) - 1))
        ax.plot([x[i, 1]], [x[i, 0]], "D", ms=6, color=EVENT_COLOR, gid=EVENT_GID)
        ax.annotate(
            f"t = {te:g} s: {label}",
            xy=(x[i, 1], x[i, 0]),
            xytext=(5, 5),
            textcoords="offset points",
            fontsize=7,
            color=EVENT_COLOR,
            gid=EVENT_GID,
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("y (east) [m]")
    ax.set_ylabel("x (north) [m]")
    ax.grid(True, alpha=0.3)
    readable_axes(ax, MIN_SPAN["m"], axis="y")
    readable_axes(ax, MIN_SPAN["m"], axis="x")
    ax.legend(loc="best", fontsize=8)  # inside a circle, where nothing is drawn
    ax.set_title(_title(run_log, "path from above (north up, east right)"), fontsize=10)
    fig.tight_layout()
    return fig


def figure_velocity(run_log: RunLog, speed_target_mps: float | None = None, events=()) -> Figure:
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
    for ax, unit in ((ax1, "m/s"), (ax2, "m/s^2")):
        ax.grid(True, alpha=0.3)
        readable_axes(ax, MIN_SPAN[unit])
        mark_events(ax, events, labels=ax is ax1)
    ax1.set_title(_title(run_log, "speed and its derivative"), fontsize=10)
    fig.tight_layout()
    return fig


def figure_attitude_error(run_log: RunLog, events=()) -> Figure:
    """Attitude error angle of R^T R_d [rad] against t [s]."""
    fig = Figure(figsize=(7, 3.2))
    ax = fig.subplots()
    ax.plot(run_log.t_s, run_log.att_err_rad, "-", lw=1.2)
    ax.set_ylabel("attitude error [rad]")
    ax.set_xlabel("t [s]")
    ax.grid(True, alpha=0.3)
    readable_axes(ax, MIN_SPAN["rad"])
    mark_events(ax, events)
    ax.set_title(_title(run_log, "attitude error"), fontsize=10)
    fig.tight_layout()
    return fig


def figure_position_error(run_log: RunLog, events=()) -> Figure:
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
    readable_axes(ax, MIN_SPAN["m"])
    mark_events(ax, events)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(_title(run_log, "position error"), fontsize=10)
    fig.tight_layout()
    return fig


def figure_estimate(run_log: RunLog, events=()) -> Figure:
    """Estimator runs: the estimate's position error x_est - x per axis [m] and its attitude
    error angle [rad] against t [s] (the truth is the log's state)."""
    from gcs_tools.estimator_metrics import attitude_errors_rad

    fig = Figure(figsize=(7, 5))
    axs = fig.subplots(2, 1, sharex=True)
    t = run_log.t_s
    err = run_log.est_position_ned_m - run_log.position_ned_m
    for i in range(3):
        axs[0].plot(t, err[:, i], "-", lw=1.0, label=AXES[i])
    axs[0].set_ylabel("x_est - x [m]")
    axs[0].legend(loc="upper right", fontsize=8)
    axs[1].plot(t, attitude_errors_rad(run_log.est_q_wxyz, run_log.q_wxyz), "-", lw=1.0)
    axs[1].set_ylabel("attitude error [rad]")
    for i, ax in enumerate(axs):
        ax.grid(True, alpha=0.3)
        mark_events(ax, events, labels=i == 0)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(_title(run_log, "estimate - truth"), fontsize=10)
    fig.tight_layout()
    return fig


def run_figures(run_log: RunLog, scenario=None) -> dict[str, Figure]:
    """The figures of one run, by name (the file is ``<name>.png``)."""
    traj = getattr(scenario, "trajectory", None)
    target = None
    if traj is not None and traj.type == "circle":
        target = abs(traj.radius_m * traj.omega_rad_s)
    events = run_events(run_log, scenario)
    figures = {
        "position": figure_position(run_log, events),
        "xy": figure_xy(run_log, scenario, events),
        "velocity": figure_velocity(run_log, target, events),
        "attitude_error": figure_attitude_error(run_log, events),
        "actuation": figure_actuation(run_log, events, mark_events, _title(run_log, "thrust, tilt, rotors, tether")),
    }
    if traj is None or traj.type == "hold":
        figures["position_error"] = figure_position_error(run_log, events)
    if "est_position_ned_m" in run_log.columns:
        figures["estimate"] = figure_estimate(run_log, events)
    return figures


def plot_run(run_log: RunLog, scenario, out_dir: str | Path) -> dict[str, Path]:
    """The figures of one run into ``out_dir``; returns {figure name: path}."""
    out_dir = Path(out_dir)
    return {name: _save(fig, out_dir / f"{name}.png") for name, fig in run_figures(run_log, scenario).items()}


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
                ylabel, unit = "att. error [rad]", "rad"
            elif sig in ("x", "y", "z"):
                k = "xyz".index(sig)
                ax.plot(t, log.position_ned_m[:, k], "-", lw=1.0)
                ax.plot(t, log.x_desired_ned_m[:, k], ":", color="k", lw=1.3)
                ylabel, unit = f"{sig} [m]", "m"
            elif sig == "speed":
                ax.plot(t, np.linalg.norm(log.velocity_ned_m_s, axis=1), lw=1.0)
                ylabel, unit = "|v| [m/s]", "m/s"
            elif sig == "pos_err":
                ax.plot(t, np.linalg.norm(log.position_ned_m - log.x_desired_ned_m, axis=1), lw=1.0)
                ylabel, unit = "|x - x_d| [m]", "m"
            else:
                raise ValueError(f"unknown signal {sig!r}")
            ax.grid(True, alpha=0.3)
            readable_axes(ax, MIN_SPAN[unit])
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


OVERLAY_SIGNALS = ("pos_err", "path_err", "att_err", "speed", "thrust", "tilt")
_OVERLAY_LABELS = {
    "pos_err": ("|x - x_d(t)| [m]", "m"),
    "path_err": ("path error [m]", "m"),
    "att_err": ("att. error [rad]", "rad"),
    "speed": ("|v| [m/s]", "m/s"),
    "thrust": ("thrust [N]", None),
    "tilt": ("tilt [deg]", None),
}


def _overlay_signal(sig: str, log: RunLog, traj, samples) -> np.ndarray:
    from gcs_tools.metrics import path_distance_m, tilt_rad

    x, xd = log.position_ned_m, log.x_desired_ned_m
    if sig == "pos_err":
        return np.linalg.norm(x - xd, axis=1)
    if sig == "path_err":
        return path_distance_m(x, traj, samples)
    if sig == "att_err":
        return log.att_err_rad
    if sig == "speed":
        return np.linalg.norm(log.velocity_ned_m_s, axis=1)
    if sig == "thrust":
        return log.thrust_n
    if sig == "tilt":
        return np.degrees(tilt_rad(log.q_wxyz))
    raise ValueError(f"unknown signal {sig!r}")


def plot_overlay(
    logs: Mapping[str, RunLog], path: str | Path, scenario=None, signals: Sequence[str] = OVERLAY_SIGNALS,
    title: str = "",
) -> Path:  # fmt: skip
    """One scenario flown by several controllers, overlaid: one panel per signal, one colour per
    controller (the key of ``logs``), the scenario's events marked and labelled. ``signals``: any
    of 'pos_err' (|x - x_d(t)| [m]), 'path_err' (distance to the path [m], needs ``scenario``),
    'att_err' [rad], 'speed' [m/s], 'thrust' [N], 'tilt' [deg]."""
    samples = None
    traj = getattr(scenario, "trajectory", None)
    if traj is not None and traj.type not in ("circle", "hold"):
        from gcs_tools.runners.plan import build_trajectory

        samples = build_trajectory(scenario).position_ned_m
    signals = [s for s in signals if s != "path_err" or traj is not None]
    fig = Figure(figsize=(7.5, 2.0 * len(signals) + 0.6))
    axs = fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0]
    events = ()
    for name, log in logs.items():
        events = events or run_events(log, scenario)
        for ax, sig in zip(axs, signals):
            ax.plot(log.t_s, _overlay_signal(sig, log, traj, samples), lw=1.0, label=name)
    for i, (ax, sig) in enumerate(zip(axs, signals)):
        ylabel, unit = _OVERLAY_LABELS[sig]
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if unit:
            readable_axes(ax, MIN_SPAN[unit])
        mark_events(ax, events, labels=i == 0)
    axs[0].legend(loc="upper right", fontsize=8, ncol=len(logs))
    axs[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, path)
