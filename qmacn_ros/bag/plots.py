"""PNG figures of ``qmacn-analyze``: metric curves over episodes and a map of one episode."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from qmacn_ros.bag.metrics import EpisodeRow, EpisodeTrace

_MODES = {"training": ("tab:blue", "o"), "inference": ("tab:orange", "s")}


def plot_metric_curves(rows: list[EpisodeRow], path: Path) -> None:
    """Reward, support rate, total QoS, overlap and consumed energy per episode; live values as crosses."""
    panels = [  # EPISODE_COLUMNS of the rows
        ("total_reward", "total reward"),
        ("mean_support_rate", "mean support rate"),
        ("mean_total_qos", "mean total QoS"),
        ("mean_overlap", "mean overlap rate tau"),
        ("energy_consumed_j", "energy consumed (all UAVs), J"),
    ]
    fig, axes = plt.subplots(3, 2, figsize=(11, 9.5), sharex=True)
    axes.flat[-1].set_visible(False)
    for ax, (key, label) in zip(axes.flat, panels, strict=False):
        for mode in sorted({r.mode for r in rows}):
            sel = [r for r in rows if r.mode == mode]
            colour, marker = _MODES.get(mode, ("tab:gray", "^"))
            ax.plot(
                [r.episode for r in sel],
                [r.columns[key] for r in sel],
                marker=marker,
                color=colour,
                label=f"{mode} (rebuilt)",
                linewidth=1,
            )
            live = [(r.episode, r.live.to_row()[key]) for r in sel if r.live is not None]
            if live:
                ax.plot(
                    [e for e, _ in live],
                    [v for _, v in live],
                    "x",
                    color="black",
                    markersize=5,
                    label=f"{mode} (live EpisodeMetrics)",
                )
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in (axes[2, 0], axes[1, 1]):  # the lowest visible panel of each column
        ax.set_xlabel("episode")
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("per-episode metrics rebuilt from the bag")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def observed_coverage_radius(trace: EpisodeTrace) -> float:
    """Largest horizontal UAV-user distance of a served link seen in the episode (NaN if none)."""
    best = math.nan
    for k, users in trace.users.items():
        for n in np.flatnonzero(users.serving >= 0):
            m = int(users.serving[n])
            if k in trace.uav and m in trace.uav[k]:
                x, y = trace.uav[k][m][:2]
                d = float(np.hypot(users.xy[n, 0] - x, users.xy[n, 1] - y))
                best = d if math.isnan(best) else max(best, d)
    return best


def plot_map(trace: EpisodeTrace, path: Path, coverage_m: float | None = None) -> None:
    """UAV trajectories over the users; users coloured by their serving UAV at the last step; coverage
    discs around the UAVs' final positions, of radius ``coverage_m`` (the sim's, from its markers) or,
    when None, the largest served distance seen in the episode."""
    fig, ax = plt.subplots(figsize=(8, 8))
    colours = plt.get_cmap("tab10")
    n_uavs = trace.n_uavs()
    last_k = max(trace.users) if trace.users else None
    radius = observed_coverage_radius(trace) if coverage_m is None else coverage_m
    source = "largest served distance seen" if coverage_m is None else "the sim's coverage markers"
    if last_k is not None:
        users = trace.users[last_k]
        served = users.serving >= 0
        ax.scatter(
            users.xy[~served, 0],
            users.xy[~served, 1],
            s=14,
            c="lightgray",
            edgecolors="gray",
            linewidths=0.5,
            label="user, not served",
            zorder=2,
        )
        for m in range(n_uavs):
            sel = users.serving == m
            if sel.any():
                ax.scatter(users.xy[sel, 0], users.xy[sel, 1], s=18, color=colours(m % 10), zorder=2)
    for m in range(n_uavs):
        traj = trace.trajectory(m)
        if not len(traj):
            continue
        colour = colours(m % 10)
        ax.plot(traj[:, 0], traj[:, 1], "-", color=colour, linewidth=1.5, label=f"UAV {m}", zorder=3)
        ax.plot(*traj[0], "o", color=colour, markersize=6, markerfacecolor="white", zorder=4)
        ax.plot(*traj[-1], "^", color=colour, markersize=9, zorder=4)
        if not math.isnan(radius):
            ax.add_patch(plt.Circle(tuple(traj[-1]), radius, color=colour, alpha=0.12, zorder=1))
    title = f"episode {trace.episode}: trajectories (o start, ^ end), users by serving UAV at step {last_k}"
    if not math.isnan(radius):
        title += f"\ncoverage discs: {source}, {radius:.0f} m"
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
