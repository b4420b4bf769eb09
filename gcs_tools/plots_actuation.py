"""The actuation figure of one run: collective thrust [N], tilt [deg], rotor speeds [rad/s] and
tether tension [N] against t [s], with the run's events marked (as every time plot,
:func:`gcs_tools.plots.mark_events`). A run on the idealised actuator has no rotor speeds (the
panel says so); a run without a tether shows its tension at 0."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from gcs_tools.metrics import tilt_rad
from gcs_tools.run_log import RunLog


def figure_actuation(run_log: RunLog, events=(), mark_events=None, title=None) -> Figure:
    """Four panels sharing t [s]: thrust f [N], tilt (body z from NED down) [deg], each rotor's
    commanded speed [rad/s] (motors numbered as sitl_common/airframe.py), tether tension [N]."""
    fig = Figure(figsize=(7, 8))
    axs = fig.subplots(4, 1, sharex=True)
    t = run_log.t_s
    axs[0].plot(t, run_log.thrust_n, lw=1.1)
    axs[0].set_ylabel("thrust f [N]")
    axs[1].plot(t, np.degrees(tilt_rad(run_log.q_wxyz)), lw=1.1)
    axs[1].set_ylabel("tilt [deg]")
    w = run_log.motor_speeds_rad_s
    if np.isfinite(w).any():
        for k in range(w.shape[1]):
            axs[2].plot(t, w[:, k], lw=0.9, label=f"motor {k + 1}")
        axs[2].legend(loc="upper right", fontsize=7, ncol=w.shape[1])
    else:
        axs[2].text(0.5, 0.5, "idealised actuator: no rotors", ha="center", va="center", transform=axs[2].transAxes)
    axs[2].set_ylabel("rotor speed [rad/s]")
    axs[3].plot(t, run_log.tether_tension_n, lw=1.1)
    axs[3].set_ylabel("tether tension [N]")
    for i, ax in enumerate(axs):
        ax.grid(True, alpha=0.3)
        if mark_events is not None:
            mark_events(ax, events, labels=i == 0)
    axs[-1].set_xlabel("t [s]")
    peak = np.nanmax(run_log.thrust_n) if len(t) and np.isfinite(run_log.thrust_n).any() else math.nan
    axs[0].set_title(title or f"actuation (thrust peak {peak:.1f} N)", fontsize=10)
    fig.tight_layout()
    return fig
