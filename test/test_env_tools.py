"""qmacn-env-info, normalisation, static placements, the PettingZoo adapter."""

import json
from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from qmacn_ros.env import EnvConfig, MobileAccessEnv, with_noise
from qmacn_ros.env.config import load_env_config
from qmacn_ros.env.info import derived_figures
from qmacn_ros.env.normalize import ObservationNormalizer, normalize_observations, normalize_state
from qmacn_ros.env.pettingzoo_env import MobileAccessParallelEnv
from qmacn_ros.env.placement import evaluate_placement, kmeans_placement, placement_reference
from qmacn_ros.experiments.env_info_cli import main
from qmacn_ros.schema import replace

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # placement support rates over 3 seeds
def test_env_info_json_default_profile(capsys):
    assert main(["--config", str(ROOT / "config" / "default.yaml"), "--json", "--seeds", "3"]) == 0
    fig = json.loads(capsys.readouterr().out)
    assert fig["hover_power_w"] == pytest.approx(128.95, abs=0.01)
    assert fig["travel_power_w"] == pytest.approx(170.3, abs=0.05)
    assert fig["battery_j"] == pytest.approx(321.2e3, abs=100)
    assert fig["noise_floor_dbm"] == pytest.approx(-65.66, abs=0.01)
    assert fig["mcs0_range_m"] == pytest.approx(626, abs=1)
    assert fig["nadir_rx_dbm"] > -78
    assert fig["warnings"] == [] and fig["energy_binds"] is True
    # Non-degenerate: a random walk serves some users, the k-means placement far more.
    assert fig["random_walk_support_rate"] > 0.1
    assert fig["kmeans_support_rate"] > 1.5 * fig["random_walk_support_rate"]
    assert fig["kmeans_support_rate"] > 1.5 * fig["random_placement_support_rate"]


@pytest.mark.slow
def test_env_info_paper_profile_is_degenerate():
    fig = derived_figures(load_env_config(ROOT / "config" / "paper.yaml"), n_seeds=2)
    assert fig["nadir_rx_dbm"] == pytest.approx(-90.0, abs=0.1)
    assert fig["kmeans_support_rate"] == 0.0 and fig["random_walk_support_rate"] == 0.0
    assert any("degenerate" in w for w in fig["warnings"])
    assert fig["energy_binds"] is False                  # a full battery outlasts 30 min of flight


def test_env_info_rejects_bad_config(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("env:\n  world:\n    altitude_m: 7000.0\n")
    assert main(["--config", str(bad)]) == 2
    assert "env.world.altitude_m" in capsys.readouterr().err
    assert main(["--config", str(tmp_path / "missing.yaml")]) == 2


def test_normalisation_ranges():
    cfg = with_noise(EnvConfig(), "none")
    cfg = replace(cfg, "env", world=replace(cfg.world, "env.world", episode_s=100.0))
    env = MobileAccessEnv(cfg, 4, seed=0)
    out = env.reset()
    rng = np.random.default_rng(0)
    for _ in range(env.steps_per_episode):
        out = env.step(rng.integers(0, 5, (4, 4)))
        obs = normalize_observations(out.observations, cfg)
        st = normalize_state(out.state, cfg)
        assert obs.dtype == np.float32 and obs.shape == out.observations.shape
        assert st.dtype == np.float32 and st.shape == out.state.shape
        assert np.all((obs[..., :2] >= 0) & (obs[..., :2] <= 1))
        d = obs[..., 2:6]
        assert np.all((d == -0.5) | ((d >= 0) & (d <= 1)))
        np.testing.assert_array_equal(d == -0.5, out.observations[..., 2:6] == -1)
        normalizer = ObservationNormalizer(cfg)  # the agents' per-observation path: the same numbers
        for b, m in ((0, 0), (3, 2)):
            np.testing.assert_array_equal(normalizer(out.observations[b, m]), obs[b, m])
        assert np.all((obs[..., 6] >= 0) & (obs[..., 6] <= 1))
        assert np.all((st >= 0) & (st <= 1))
    assert np.any(st[:, 100:] > 0.3)
    with pytest.raises(ValueError, match="obs_dim"):
        normalize_observations(np.zeros((2, 6)), cfg)
    with pytest.raises(ValueError, match="state_dim"):
        normalize_state(np.zeros((2, 10)), cfg)


def test_observation_normalisation_by_hand():
    """o_m = [x, y, d_m0 .. d_m3, e_m] on the default 3 km map, D_th 1500 m, battery 5870 mAh x 15.2 V."""
    cfg = EnvConfig()
    battery = 5.870 * 3600.0 * 15.2  # J
    raw = np.array([1500.0, 750.0, 0.0, 600.0, -1.0, 1500.0, battery / 4.0])
    expected = np.array([0.5, 0.25, 0.0, 0.4, -0.5, 1.0, 0.25], dtype=np.float32)   # -1: OUT_OF_RANGE
    np.testing.assert_allclose(ObservationNormalizer(cfg)(raw), expected, rtol=1e-6)
    assert ObservationNormalizer(cfg)(raw).dtype == np.float32
    np.testing.assert_array_equal(normalize_observations(raw[None, None], cfg)[0, 0],
                                  ObservationNormalizer(cfg)(raw))
    with pytest.raises(ValueError, match="obs_dim = 7"):
        ObservationNormalizer(cfg)(raw[:6])


def test_kmeans_finds_separated_clusters():
    rng = np.random.default_rng(0)
    centres = np.array([[500.0, 500.0], [2500.0, 500.0], [500.0, 2500.0], [2500.0, 2500.0]])
    users = np.concatenate([c + rng.normal(0, 30, (6, 2)) for c in centres])
    found = kmeans_placement(users, 4, rng)
    dist = np.linalg.norm(found[:, None] - centres[None], axis=2).min(axis=0)
    assert np.all(dist < 40)


def test_kmeans_is_a_converged_best_of_restarts_and_reproducible():
    users = np.random.default_rng(3).random((25, 2)) * 3000.0
    found = kmeans_placement(users, 4, np.random.default_rng(1))
    label = ((users[:, None] - found[None]) ** 2).sum(-1).argmin(1)
    # Lloyd converged: each centre is the mean of the users nearest to it
    np.testing.assert_allclose(found, [users[label == j].mean(0) for j in range(4)], atol=1e-9)
    np.testing.assert_array_equal(found, kmeans_placement(users, 4, np.random.default_rng(1)))
    inertia = ((users[:, None] - found[None]) ** 2).sum(-1).min(1).sum()
    once = [kmeans_placement(users, 4, np.random.default_rng(s), restarts=1) for s in range(20)]
    assert inertia <= min(((users[:, None] - c[None]) ** 2).sum(-1).min(1).sum() for c in once) + 1e-6


def test_kmeans_with_fewer_distinct_users_than_uavs_puts_a_uav_on_each():
    users = np.array([[100.0, 200.0], [100.0, 200.0], [900.0, 50.0]])
    found = kmeans_placement(users, 4, np.random.default_rng(0))
    assert found.shape == (4, 2)
    assert {tuple(c) for c in found} == {(100.0, 200.0), (900.0, 50.0)}
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        kmeans_placement(np.empty((0, 2)), 4, np.random.default_rng(0))


def test_placement_above_every_user_serves_all():
    cfg = EnvConfig()
    users = np.array([[[300.0, 300.0], [2700.0, 300.0], [300.0, 2700.0], [2700.0, 2700.0]]])
    res = evaluate_placement(cfg, users, users, np.full((1, 4), 50.0), np.full((1, 4), 2))
    assert res["support_rate"][0] == 1.0 and res["overlap"][0] == 0.0
    assert res["reward"][0] == pytest.approx(0.01 * 4 * np.log(51.0))
    ref = placement_reference(cfg, [1, 2, 3], "kmeans")
    rnd = placement_reference(cfg, [1, 2, 3], "random")
    assert ref["uav_xy"].shape == (3, 4, 2)
    assert ref["support_rate"].mean() > rnd["support_rate"].mean()


def test_pettingzoo_parallel_api():
    env = MobileAccessParallelEnv(with_noise(EnvConfig(), "dual"), seed=0)
    parallel_api_test(env, num_cycles=200)
    env.reset(seed=1)
    assert env.state().shape == (200,) and env.state().dtype == np.float32
    assert env.observation_space("uav_0").shape == (7,)


@pytest.mark.slow
def test_env_info_text_output_warns_for_the_paper_profile(capsys):
    assert main(["--config", str(ROOT / "config" / "paper.yaml"), "--seeds", "1"]) == 0
    out = capsys.readouterr().out
    assert "hover_power_w" in out and "WARNING: degenerate" in out
    assert "gps_noise_rms_m" in out


def test_pettingzoo_dead_uavs_are_terminated():
    cfg = EnvConfig()
    cfg = replace(cfg, "env", uav=replace(cfg.uav, "env.uav", initial_charge=(0.002, 0.002)))
    env = MobileAccessParallelEnv(cfg, seed=0)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"uav_0", "uav_1", "uav_2", "uav_3"}
    with pytest.raises(ValueError, match="agent"):
        env.step({"uav_9": 0})
    _, rewards, terminations, truncations, _ = env.step(dict.fromkeys(env.agents, 1))
    assert all(terminations.values()) and not any(truncations.values())
    assert set(rewards.values()) == {0.0} and env.agents == []
