"""Reward and return bounds of a profile (qmacn_ros.env.bounds) against numbers derived by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.env.bounds import max_user_quality, return_upper_bound, reward_scale_for, reward_upper_bound
from qmacn_ros.env.placement import evaluate_placement, placement_reference
from qmacn_ros.schema import replace

DEFAULT = "config/default.yaml"


def test_default_profile_by_hand():
    """w_c 0.01, N 25; best classes: gaming ln(1 * 500 + 1) = 6.2166, web ln(101), video sigmoid."""
    cfg = load_env_config(DEFAULT)
    q = max_user_quality(cfg)
    assert q["gaming"] == pytest.approx(math.log(501.0), rel=1e-12)
    assert q["web"] == pytest.approx(math.log(101.0), rel=1e-12)
    assert q["video"] == pytest.approx(1.0 / (1.0 + math.exp(-0.01 * (2500.0 - 1024.0))), rel=1e-12)
    r_max = 0.01 * 25 * math.log(501.0)
    assert r_max == pytest.approx(1.55415, abs=1e-5)
    assert reward_upper_bound(cfg) == pytest.approx(r_max, rel=1e-12)
    assert return_upper_bound(cfg, 0.98) == pytest.approx(r_max / 0.02, rel=1e-12)          # 77.7
    assert return_upper_bound(cfg, 0.98, 180) == pytest.approx(r_max * (1 - 0.98**180) / 0.02, rel=1e-12)
    assert return_upper_bound(cfg, 0.98, 0) == 0.0
    assert reward_scale_for(cfg, 0.98, 10.0) == pytest.approx(10.0 / (r_max / 0.02), rel=1e-12)
    with pytest.raises(ValueError, match="gamma"):
        return_upper_bound(cfg, 1.0)
    with pytest.raises(ValueError, match="value_bound"):
        reward_scale_for(cfg, 0.98, 0.0)


def test_bound_follows_the_classes_drawn_and_the_mcs_cap():
    cfg = load_env_config(DEFAULT)
    traffic = replace(cfg.traffic, "env.traffic", class_probabilities=(1.0, 0.0, 0.0))
    video_only = replace(cfg, "env", traffic=traffic)
    assert set(max_user_quality(video_only)) == {"video"}
    assert reward_upper_bound(video_only) == pytest.approx(0.25 / (1.0 + math.exp(-14.76)), rel=1e-12)
    # a top MCS rate of 400 Mbps caps the gaming rate below its 500 Mbps request: ln(401)
    mcs = cfg.channel.mcs_rate_mbps[:2]
    capped = replace(cfg, "env", channel=replace(cfg.channel, "env.channel", mcs_rate_mbps=(27.5, 400.0),
                                                 mcs_sensitivity_dbm=cfg.channel.mcs_sensitivity_dbm[:2]))
    assert mcs == (27.5, 385.0)
    assert reward_upper_bound(capped) == pytest.approx(0.25 * math.log(401.0), rel=1e-12)
    more = replace(cfg, "env", world=replace(cfg.world, "env.world", n_users=50),
                   reward=replace(cfg.reward, "env.reward", weight=0.02))
    assert reward_upper_bound(more) == pytest.approx(4 * reward_upper_bound(cfg), rel=1e-12)


def test_the_bound_is_attained_and_never_exceeded():
    cfg = load_env_config(DEFAULT)
    r_max = reward_upper_bound(cfg)
    # 25 gaming users asking 500 Mbps right under UAV 0 (nadir: MCS6, 1540 Mbps), the others > 2 km away
    users = np.full((1, 25, 2), 500.0)
    uavs = np.array([[[500.0, 500.0], [2900.0, 2900.0], [2900.0, 100.0], [100.0, 2900.0]]])
    out = evaluate_placement(cfg, uavs, users, np.full((1, 25), 500.0), np.full((1, 25), 1))
    assert float(out["overlap"][0]) == 0.0 and float(out["support_rate"][0]) == 1.0
    assert float(out["reward"][0]) == pytest.approx(r_max, rel=1e-12)
    # random walks and k-means placements stay below it
    seeds = list(range(16))
    assert np.all(placement_reference(cfg, seeds, "kmeans")["reward"] <= r_max)
    env = MobileAccessEnv(cfg, len(seeds))
    out = env.reset(episode_seeds=seeds)
    rng = np.random.default_rng(0)
    rewards = []
    while not out.truncated[0]:
        out = env.step(rng.integers(0, 5, (len(seeds), 4)))
        rewards.append(out.reward)
    rewards = np.asarray(rewards)
    assert rewards.min() >= 0.0 and 0.0 < rewards.max() <= r_max
