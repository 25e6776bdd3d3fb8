"""Bounds of the reward of a profile: the largest per-step reward and the largest discounted return.

Eq. (reward): r = w_c * sum_m 1(e_m) sum_n c_mn q_mn * F(tau), with sum_m c_mn <= 1 (a user is served by at
most one UAV), F = 1 - tau (default) or tau (the literal form), both in [0, 1] since tau in [0, 1], and
q_mn of Eq. (quality) increasing in the served rate kappa = min(MCS rate, request) (docs/environment.md).
So every user contributes at most the largest q its class can reach,

    q_max(class) = q(min(top MCS rate, top request of the class)),

over the classes drawn with positive probability, and r <= w_c * N * max_class q_max(class). The bound is
attained by N users of the best class requesting its top rate, all served at or above that rate by UAVs
with no overlap (tau = 0 for 1 - tau; for the tau form it needs tau = 1, every user in reach of two UAVs).
r >= 0 always (q >= 0 because w_d >= 1 and the sigmoid is positive). Pure functions of the config.
"""

from __future__ import annotations

import math

import numpy as np

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.quality import TRAFFIC_CLASSES, quality


def max_user_quality(config: EnvConfig) -> dict[str, float]:
    """q_max of each traffic class drawn with positive probability (Eq. quality at its best served rate)."""
    tr, top_rate = config.traffic, max(config.channel.mcs_rate_mbps)
    tops = (tr.video_rate_mbps[1], tr.gaming_rate_mbps[1], tr.web_rate_mbps[1])
    return {name: float(quality(np.array([min(top_rate, hi)]), np.array([c]), tr)[0])
            for c, (name, hi, p) in enumerate(zip(TRAFFIC_CLASSES, tops, tr.class_probabilities, strict=True))
            if p > 0.0}


def reward_upper_bound(config: EnvConfig) -> float:
    """The largest per-step reward r_max of Eq. (reward) for this profile (reward >= 0 always)."""
    return config.reward.weight * config.world.n_users * max(max_user_quality(config).values())


def return_upper_bound(config: EnvConfig, gamma: float, horizon: int | None = None) -> float:
    """Largest discounted return: r_max (1 - gamma^H) / (1 - gamma) over ``horizon`` H steps, or r_max / (1 -
    gamma) for an unbounded horizon (what a value bootstrapped through the time limit can reach)."""
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must be in [0, 1), got {gamma!r}")
    r_max = reward_upper_bound(config)
    if horizon is None:
        return r_max / (1.0 - gamma)
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 0:
        raise ValueError(f"horizon must be a non-negative integer or None, got {horizon!r}")
    return r_max * (1.0 - gamma**horizon) / (1.0 - gamma)


def reward_scale_for(config: EnvConfig, gamma: float, value_bound: float) -> float:
    """The factor that maps the largest discounted return onto ``value_bound`` (e.g. beta_c):
    value_bound * (1 - gamma) / r_max, so that scaled returns lie in [0, value_bound]."""
    if not (value_bound > 0.0 and math.isfinite(value_bound)):
        raise ValueError(f"value_bound must be a positive finite number, got {value_bound!r}")
    return value_bound / return_upper_bound(config, gamma)


__all__ = ["max_user_quality", "return_upper_bound", "reward_scale_for", "reward_upper_bound"]
