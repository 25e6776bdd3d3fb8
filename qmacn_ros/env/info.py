"""The derived figures of a profile's ``env`` section, with the k-means, tiling and random-walk support
that say whether the world is trivial or hopeless at its scale (docs/environment.md "Scale profiles");
``qmacn-env-info`` (experiments/env_info_cli.py) prints them with the networks' cost."""

from __future__ import annotations

import math

import numpy as np

from qmacn_ros.env.channel import boresight_rx_dbm, noise_floor_dbm, range_for_level_m
from qmacn_ros.env.config import EnvConfig, NoiseConfig
from qmacn_ros.env.energy import battery_energy_j, hover_power, travel_power
from qmacn_ros.env.mobile_access import MobileAccessEnv
from qmacn_ros.env.noise import noise_model
from qmacn_ros.env.placement import best_tiling, fly_to_targets, placement_reference

#: a user-blind tiling serving at least this share of the users leaves a fleet nothing to learn (trivial)
TRIVIAL_SUPPORT = 0.9
#: the k-means oracle serving less than this share: too few users can be served at all (hopeless)
HOPELESS_SUPPORT = 0.2


def noise_figures(noise: NoiseConfig) -> dict:
    """Regime, model names and the models' summaries (qmacn_ros.env.noise registry) in force."""
    n = noise.active()
    return {"noise_regime": n.regime, "state_noise_model": n.state_model,
            "action_noise_model": n.action_model, **noise_model(n.state_model, "state").summary(n),
            **noise_model(n.action_model, "action").summary(n)}


def derived_figures(config: EnvConfig, n_seeds: int = 8, seed: int = 0) -> dict:
    """Physical figures, static-placement and random-walk service over ``n_seeds`` episodes, warnings."""
    w, ch = config.world, config.channel
    hover, travel, battery = hover_power(config.uav), travel_power(config.uav), battery_energy_j(config.uav)
    low_charge = battery * config.uav.initial_charge[0]
    mcs0 = ch.mcs_sensitivity_dbm[0]
    mcs0_range = range_for_level_m(mcs0, ch)
    footprint = math.sqrt(mcs0_range**2 - w.altitude_m**2) if mcs0_range > w.altitude_m else 0.0
    nadir = float(boresight_rx_dbm(w.altitude_m, ch))
    seeds = np.random.default_rng(seed).integers(0, 2**63 - 1, size=n_seeds)
    kmeans = placement_reference(config, seeds, "kmeans", seed)
    tiling = best_tiling(config)
    tiled = placement_reference(config, seeds, "tiling", seed)
    flown = fly_to_targets(config, seeds, tiling["uav_xy"])   # from the centre, station keeping on GPS
    random = placement_reference(config, seeds, "random", seed)
    walk = _random_walk(config, seeds, seed)
    figures = {
        "hover_power_w": hover,
        "travel_power_w": travel,
        "battery_j": battery,
        "hover_endurance_s": battery / hover,
        "travel_endurance_s": battery / travel,
        # True: a UAV starting at the lowest initial charge and moving every step runs dry before T.
        "energy_binds": bool(low_charge / travel < w.episode_s),
        "noise_floor_dbm": noise_floor_dbm(ch),
        "nadir_rx_dbm": nadir,
        "mcs0_range_m": mcs0_range,
        "footprint_radius_m": footprint,
        "steps_per_episode": config.steps_per_episode,
        "n_uavs": w.n_uavs,
        "n_users": w.n_users,
        "users_per_uav": w.n_users / w.n_uavs,
        "users_per_km2": w.n_users / (w.width_m * w.height_m / 1e6),
        "move_length_m": config.uav.speed_mps * w.step_s,
        **noise_figures(config.noise),   # the regime's; gps_noise_rms_m None: infinite variance
        "seeds": int(n_seeds),
        "kmeans_support_rate": float(kmeans["support_rate"].mean()),
        "kmeans_reward_per_step": float(kmeans["reward"].mean()),
        "random_placement_support_rate": float(random["support_rate"].mean()),
        # the user-blind ceiling: the best grid tiling for users uniform on the map (placement.best_tiling)
        "tiling_offset_m": list(tiling["offset_xy"]),
        "tiling_expected_support": tiling["expected_support"],
        "tiling_support_rate": float(tiled["support_rate"].mean()),
        "tiling_reward_per_step": float(tiled["reward"].mean()),
        "tiling_flown_support_rate": float(flown["support_rate"].mean()),
        "tiling_flown_reward_per_step": float(flown["reward"].mean()),
        "random_walk_support_rate": walk["support_rate"],
        "random_walk_reward_per_step": walk["reward"],
    }
    warnings = []
    if nadir < mcs0:
        warnings.append(f"degenerate: the nadir Rx {nadir:.1f} dBm is below MCS0's {mcs0:.0f} dBm (altitude "
                        f"{w.altitude_m:g} m > MCS0 range {mcs0_range:.0f} m): no user can be served")
    elif figures["kmeans_support_rate"] == 0.0:
        warnings.append("degenerate: even the k-means placement serves no user")
    warnings += scale_warnings(figures)
    if low_charge / hover < w.episode_s:
        warnings.append("a hovering UAV can empty its battery before the end of the episode")
    figures["warnings"] = warnings
    return figures


def scale_warnings(figures: dict) -> list[str]:
    """Whether the world is trivial (a user-blind tiling or a random walk serves nearly everyone) or
    hopeless (even the k-means oracle serves few) at its scale: the checks a scale profile must pass."""
    blind = max(figures["tiling_support_rate"], figures["random_walk_support_rate"])
    if blind >= TRIVIAL_SUPPORT:
        return [f"trivial: a user-blind placement serves {blind:.1%} of the users "
                f"(>= {TRIVIAL_SUPPORT:.0%}): too many UAVs for the map (grow width_m and height_m with "
                f"n_uavs, config/scale*.yaml)"]
    if 0.0 < figures["kmeans_support_rate"] < HOPELESS_SUPPORT:
        return [f"hopeless: even the k-means placement serves only {figures['kmeans_support_rate']:.1%} of "
                f"the users (< {HOPELESS_SUPPORT:.0%}): the map is too large for the fleet"]
    return []


def _random_walk(config: EnvConfig, seeds: np.ndarray, seed: int) -> dict[str, float]:
    env = MobileAccessEnv(config, batch_size=len(seeds))
    env.reset(episode_seeds=seeds)
    rng = np.random.default_rng(seed)
    support, reward = [], []
    for _ in range(env.steps_per_episode):
        out = env.step(rng.integers(0, env.n_actions, size=(env.batch_size, env.n_uavs)))
        support.append(out.info.support_rate.mean())
        reward.append(out.reward.mean())
    return {"support_rate": float(np.mean(support)), "reward": float(np.mean(reward))}
