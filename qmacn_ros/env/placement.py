"""Static placements of the fleet and their service: the k-means reference (full knowledge of the users),
uniformly random placements and the best user-blind tiling (the ceiling for actors that never see the
users). Used by ``qmacn-env-info`` and as the training's "static placement" baseline; fixed
station-keeping policies fly to such placements (``fly_to_targets``).
"""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np
from scipy.cluster.vq import kmeans2

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.links import LinkModel

Method = Literal["kmeans", "random", "tiling"]


def kmeans_placement(user_xy: np.ndarray, n_uavs: int, rng: np.random.Generator, *,
                     restarts: int = 8, iterations: int = 100) -> np.ndarray:
    """k-means of ``user_xy`` (N, 2) -> (n_uavs, 2): the lowest-inertia result of ``restarts`` runs of
    SciPy's ``kmeans2`` (k-means++ seeding from ``rng``, ``iterations`` Lloyd steps; a centre that loses
    every point stays where it was). Fewer distinct users than UAVs: the users themselves (inertia 0).
    docs/environment.md "Static placement reference" has its check against the hand-written version."""
    pts = np.asarray(user_xy, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
        raise ValueError(f"user_xy must be (N, 2) with N >= 1, got {pts.shape}")
    distinct = np.unique(pts, axis=0)
    if len(distinct) <= n_uavs:          # kmeans2's ++ seeding would divide by a zero total distance
        return distinct[np.arange(n_uavs) % len(distinct)]
    best, best_inertia = None, np.inf
    for _ in range(restarts):
        with warnings.catch_warnings():  # an emptied cluster keeps its centre (kmeans2 warns each time)
            warnings.filterwarnings("ignore", "One of the clusters is empty", UserWarning)
            centres, _ = kmeans2(pts, n_uavs, iter=iterations, minit="++", rng=rng)
        inertia = ((pts[:, None, :] - centres[None]) ** 2).sum(-1).min(1).sum()
        if inertia < best_inertia:
            best, best_inertia = centres, inertia
    return best


def random_placement(config: EnvConfig, rng: np.random.Generator) -> np.ndarray:
    """Uniformly random UAV positions on the map, (M, 2)."""
    w = config.world
    return rng.random((w.n_uavs, 2)) * np.array([w.width_m, w.height_m])


def evaluate_placement(config: EnvConfig, uav_xy: np.ndarray, user_xy: np.ndarray,
                       requested_mbps: np.ndarray, traffic_class: np.ndarray) -> dict[str, np.ndarray]:
    """Service of fixed fleets ``uav_xy`` (B, M, 2) over users (B, N, ...), all UAVs alive.

    Returns (B,) arrays ``support_rate``, ``total_qos``, ``overlap`` and ``reward`` (the per-step
    reward of Eq. (reward) while hovering there).
    """
    uav_xy = np.asarray(uav_xy, dtype=float)
    B, M, _ = uav_xy.shape
    uav_xyz = np.concatenate([uav_xy, np.full((B, M, 1), config.world.altitude_m)], axis=2)
    user_xyz = np.concatenate([np.asarray(user_xy, float), np.zeros((B, user_xy.shape[1], 1))], axis=2)
    link = LinkModel(config).evaluate(uav_xyz, user_xyz, np.ones((B, M), bool),
                                      np.asarray(requested_mbps, float), np.asarray(traffic_class))
    total_qos = (link.served * link.qos_mn).sum(axis=(1, 2))
    tau = link.overlap
    factor = 1.0 - tau if config.reward.overlap_form == "one_minus_tau" else tau
    return {
        "support_rate": link.served.any(axis=1).mean(axis=1),
        "total_qos": total_qos,
        "overlap": tau,
        "reward": config.reward.weight * total_qos * factor,
    }


def placement_reference(config: EnvConfig, episode_seeds: np.ndarray | list[int], method: Method = "kmeans",
                        seed: int = 0) -> dict[str, np.ndarray]:
    """Static-placement metrics for the users of the given episodes (as ``MobileAccessEnv`` draws them).

    Also returns ``uav_xy`` (B, M, 2), the placements evaluated.
    """
    from qmacn_ros.env.mobile_access import MobileAccessEnv

    seeds = np.asarray(episode_seeds, dtype=np.int64).reshape(-1)
    env = MobileAccessEnv(config, batch_size=len(seeds))
    info = env.reset(episode_seeds=seeds).info
    rng = np.random.default_rng(seed)
    if method == "kmeans":
        xy = np.stack([kmeans_placement(u, config.world.n_uavs, rng) for u in info.user_xy])
    elif method == "random":
        xy = np.stack([random_placement(config, rng) for _ in seeds])
    elif method == "tiling":   # user-blind: the same placement for every episode
        xy = np.broadcast_to(best_tiling(config)["uav_xy"], (len(seeds), config.world.n_uavs, 2)).copy()
    else:
        raise ValueError(f"method must be 'kmeans', 'random' or 'tiling', got {method!r}")
    out = evaluate_placement(config, xy, info.user_xy, info.requested_rate_mbps, info.traffic_class)
    out["uav_xy"] = xy
    return out


# ------------------------------------------------------------------ fixed policies flying to targets
def station_keeping_actions(gps_xy: np.ndarray, target_xy: np.ndarray, move_m: float) -> np.ndarray:
    """(B, M) actions of a fixed decentralised policy: each UAV takes the move (or hover, preferred on ties)
    that brings its GPS-reported position ``gps_xy`` (B, M, 2) closest to its target (B, M, 2).

    It sees only its own observation (the position entries) and a fixed target, so GPS errors mislead it and
    wind pushes it off station between decisions: the probe the noise regimes are calibrated with.
    """
    from qmacn_ros.env.mobile_access import MOVES

    cand = np.asarray(gps_xy, float)[..., None, :] + MOVES * move_m                 # (B, M, 5, 2)
    d2 = ((cand - np.asarray(target_xy, float)[..., None, :]) ** 2).sum(-1)
    return d2.argmin(-1)


def fly_to_targets(config: EnvConfig, episode_seeds: np.ndarray | list[int],
                   target_xy: np.ndarray | None = None, *, method: Method = "kmeans", seed: int = 0,
                   feedback: bool = True, start: Literal["centre", "targets"] = "centre"
                   ) -> dict[str, np.ndarray]:
    """Episodes of ``MobileAccessEnv`` (the noise of ``config``) flown by :func:`station_keeping_actions`
    to ``target_xy`` (B, M, 2) or (M, 2), or, if None, to the ``method`` placement of each episode's
    users (:func:`placement_reference`).

    ``feedback`` True: the policy steers by its GPS-reported position (closed loop); False: by dead
    reckoning, the position its commanded moves alone would give (open loop: the ideal episode's actions,
    blind to wind and GPS). ``start`` "centre": from the map centre (as every episode starts);
    "targets": the UAVs are put on their targets at reset (the static placement; with ``feedback`` False
    they hover there all episode). Per-episode (B,) means over the steps: ``support_rate``, ``reward``;
    ``return`` the undiscounted sum of rewards, ``uav_xy`` the targets.
    """
    from qmacn_ros.env.mobile_access import MOVES, MobileAccessEnv

    seeds = np.asarray(episode_seeds, dtype=np.int64).reshape(-1)
    if target_xy is None:
        target_xy = placement_reference(config, seeds, method, seed)["uav_xy"]
    target = np.broadcast_to(np.asarray(target_xy, float), (len(seeds), config.world.n_uavs, 2))
    if start not in ("centre", "targets"):
        raise ValueError(f"start must be 'centre' or 'targets', got {start!r}")
    env = MobileAccessEnv(config, batch_size=len(seeds))
    out = env.reset(episode_seeds=seeds, start_xy=target if start == "targets" else None)
    believed = out.info.uav_xy.copy()
    move_m = config.uav.speed_mps * config.world.step_s
    upper = np.array([config.world.width_m, config.world.height_m])
    support, reward = [], []
    while not out.truncated[0]:
        actions = station_keeping_actions(out.observations[..., :2] if feedback else believed, target, move_m)
        believed = np.clip(believed + MOVES[actions] * move_m, 0.0, upper)
        out = env.step(actions)
        support.append(out.info.support_rate)
        reward.append(out.reward)
    support_a, reward_a = np.asarray(support), np.asarray(reward)
    return {"support_rate": support_a.mean(0), "reward": reward_a.mean(0), "return": reward_a.sum(0),
            "uav_xy": target}


# ------------------------------------------------------------------ user-blind placement (the ceiling)
def footprint_radius_m(config: EnvConfig) -> float:
    """Horizontal radius within which a UAV's boresight power reaches MCS0 (0 if never)."""
    from qmacn_ros.env.channel import range_for_level_m

    reach = range_for_level_m(config.channel.mcs_sensitivity_dbm[0], config.channel)
    alt = config.world.altitude_m
    return float(np.sqrt(reach**2 - alt**2)) if reach > alt else 0.0


def tiling_shape(n_uavs: int) -> tuple[int, int]:
    """(columns, rows) of the most nearly square grid with columns x rows = n_uavs, columns >= rows."""
    rows = max(r for r in range(1, int(np.sqrt(n_uavs)) + 1) if n_uavs % r == 0)
    return n_uavs // rows, rows


def tiling_placement(config: EnvConfig, offset_xy: tuple[float, float]) -> np.ndarray:
    """(M, 2) UAV positions of a regular grid (:func:`tiling_shape`) whose outer columns/rows lie
    ``offset_xy`` [m] in from the map's edges (one column/row: the map's middle line)."""
    w = config.world
    cols, rows = tiling_shape(w.n_uavs)

    def axis(n: int, extent: float, offset: float) -> np.ndarray:
        if not 0.0 <= offset <= extent / 2.0:
            raise ValueError(f"tiling offset must be in [0, {extent / 2:g}] m, got {offset!r}")
        return np.array([extent / 2.0]) if n == 1 else np.linspace(offset, extent - offset, n)

    xs, ys = axis(cols, w.width_m, offset_xy[0]), axis(rows, w.height_m, offset_xy[1])
    return np.array([[x, y] for y in ys for x in xs])


def coverage_fraction(config: EnvConfig, uav_xy: np.ndarray, resolution: int = 150) -> np.ndarray:
    """Expected support rate of fixed fleets ``uav_xy`` (K, M, 2) for users uniform on the map, ignoring
    interference (docs/environment.md: it practically never limits the default geometry): the share of a
    ``resolution`` x ``resolution`` grid of cell centres within the footprint of some UAV, (K,)."""
    w = config.world
    r2 = footprint_radius_m(config) ** 2
    gx = (np.arange(resolution) + 0.5) / resolution * w.width_m
    gy = (np.arange(resolution) + 0.5) / resolution * w.height_m
    pts = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)
    uav_xy = np.asarray(uav_xy, dtype=float)
    out = np.empty(len(uav_xy))
    for i in range(0, len(uav_xy), 8):
        d2 = ((pts[None, None] - uav_xy[i:i + 8, :, None, :]) ** 2).sum(-1)        # (k, M, P)
        out[i:i + 8] = ((d2 <= r2) & (r2 > 0.0)).any(axis=1).mean(axis=1)
    return out


def best_tiling(config: EnvConfig, *, step_m: float = 10.0, resolution: int = 150, tolerance: float = 0.002,
                rounds: int = 2) -> dict:
    """The user-blind static placement: the grid tiling whose edge offsets maximise the expected support
    (:func:`coverage_fraction`) for users uniform on the map, found by coordinate search over each
    offset in steps of ``step_m``. Where the optimum is a plateau (every offset keeping the footprints
    disjoint and inside the map serves the same share), the middle of the offsets within ``tolerance``
    of the best is taken: the most margin against drift. Returns ``offset_xy``, ``uav_xy`` (M, 2),
    ``expected_support`` and ``plateau_m`` ((lo, hi) of the last search along x and along y)."""
    w = config.world
    offset = [w.width_m / (2 * tiling_shape(w.n_uavs)[0]), w.height_m / (2 * tiling_shape(w.n_uavs)[1])]
    extents = (w.width_m, w.height_m)
    plateau: list[tuple[float, float]] = [(offset[0], offset[0]), (offset[1], offset[1])]
    for _ in range(rounds):
        for axis in (0, 1):
            cand = np.arange(0.0, extents[axis] / 2.0 + 1e-9, step_m)
            fleets = []
            for c in cand:
                o = list(offset)
                o[axis] = float(c)
                fleets.append(tiling_placement(config, (o[0], o[1])))
            value = coverage_fraction(config, np.stack(fleets), resolution)
            good = cand[value >= value.max() - tolerance]
            offset[axis] = float(good[len(good) // 2])
            plateau[axis] = (float(good.min()), float(good.max()))
    xy = tiling_placement(config, (offset[0], offset[1]))
    return {"offset_xy": (offset[0], offset[1]), "uav_xy": xy,
            "expected_support": float(coverage_fraction(config, xy[None], resolution)[0]),
            "plateau_m": (plateau[0], plateau[1])}
