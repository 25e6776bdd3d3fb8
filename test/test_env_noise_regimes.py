"""Noise regimes (paper / strong) and the noise-model registry (issue 14 item 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from qmacn_ros.env import MobileAccessEnv, load_env_config, with_noise
from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.info import noise_figures
from qmacn_ros.env.noise import NOISE_MODELS, NoiseModel, noise_model, register_noise_model, wind
from qmacn_ros.env.placement import evaluate_placement, fly_to_targets, placement_reference
from qmacn_ros.schema import ConfigError, replace

DEFAULT = "config/default.yaml"


def _short(cfg: EnvConfig, episode_s: float = 300.0) -> EnvConfig:
    return replace(cfg, "env", world=replace(cfg.world, "env.world", episode_s=episode_s))


def _gps_and_wind(cfg: EnvConfig, seeds: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    env = MobileAccessEnv(cfg, len(seeds))
    out = env.reset(episode_seeds=seeds)
    errors, winds, xy = [out.info.gps_xy - out.info.uav_xy], [], []
    rng = np.random.default_rng(5)
    while not out.truncated[0]:
        out = env.step(rng.integers(0, 5, (len(seeds), env.n_uavs)))
        errors.append(out.info.gps_xy - out.info.uav_xy)
        winds.append(out.info.wind_xy_mps)
        xy.append(out.info.uav_xy)
    return np.stack(errors), np.stack(winds), np.stack(xy)


def test_profiles_select_the_paper_regime_and_carry_the_strong_one():
    cfg = load_env_config(DEFAULT)
    assert cfg.noise.regime == "paper" and cfg.noise.active() is cfg.noise
    strong = with_noise(cfg, "dual", "strong")
    assert strong.noise_mode == "dual" and strong.noise.regime == "strong"
    assert strong.noise.active().gps_unit_m == 30.0 and strong.noise.active().wind_coupling == 1.0
    assert strong.noise.gps_unit_m == 5.0                     # the profile's own values are kept
    assert with_noise(strong, "none").noise.regime == "strong"   # regime None keeps it
    with pytest.raises(ConfigError, match=r"env\.noise\.regime"):
        with_noise(cfg, "dual", "huge")
    with pytest.raises(ConfigError, match=r"env\.noise\.regime"):
        replace(cfg.noise, "env.noise", regime="huge")


def test_strong_regime_scales_the_same_draws_and_keeps_episodes_pure():
    """Same episode seeds: GPS errors x 30/5 exactly, the same wind, positions drift by coupling 1.0."""
    cfg = _short(load_env_config(DEFAULT))
    seeds = [11, 12, 13]
    gps_p, wind_p, _ = _gps_and_wind(with_noise(cfg, "dual", "paper"), seeds)
    gps_s, wind_s, _ = _gps_and_wind(with_noise(cfg, "dual", "strong"), seeds)
    assert np.any(gps_p != 0.0)
    np.testing.assert_allclose(gps_s, gps_p * 6.0, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(wind_s, wind_p)
    # one episode of the batch replays alone (a pure function of its seed) in the strong regime
    gps_1, wind_1, _ = _gps_and_wind(with_noise(cfg, "dual", "strong"), [12])
    np.testing.assert_allclose(gps_1[:, 0], gps_s[:, 1], rtol=0, atol=1e-9)   # up to the subtraction
    np.testing.assert_array_equal(wind_1[:, 0], wind_s[:, 1])


def test_wind_drift_uses_the_regimes_coupling():
    """Hovering (action 0) in the middle of the map: each step moves by coupling x wind x 10 s."""
    cfg = _short(load_env_config(DEFAULT), 50.0)
    for regime, coupling in (("paper", 0.1), ("strong", 1.0)):
        env = MobileAccessEnv(with_noise(cfg, "action", regime), 1)
        out = env.reset(episode_seeds=[3])
        before = out.info.uav_xy.copy()
        out = env.step(np.zeros((1, 4), dtype=int))
        drift = np.repeat((coupling * 10.0 * out.info.wind_xy_mps)[:, None, :], 4, axis=1)
        assert np.all(np.abs(drift) > 0.0)
        np.testing.assert_allclose(out.info.uav_xy - before, drift, rtol=1e-9)


def test_strong_gps_error_follows_the_scaled_law():
    """KS of the env's strong-regime GPS errors / 30 m against the generalized-Cauchy CDF."""
    from qmacn_ros.env.noise import gps_cdf

    cfg = _short(load_env_config(DEFAULT), 600.0)
    gps, _, _ = _gps_and_wind(with_noise(cfg, "state", "strong"), [1, 2, 3, 4])
    law = {"k": 0.2, "v": 40.0, "sigma2": 0.22}
    z = gps.ravel() / 30.0
    assert stats.kstest(z, lambda x: gps_cdf(x, **law)).pvalue > 1e-3
    assert stats.kstest(z * 6.0, lambda x: gps_cdf(x, **law)).pvalue < 1e-6      # the paper unit fails


def test_noise_summaries_against_independent_numbers():
    cfg = load_env_config(DEFAULT)
    paper, strong = noise_figures(cfg.noise), noise_figures(with_noise(cfg, "dual", "strong").noise)
    assert paper["gps_noise_rms_m"] == pytest.approx(5.0, rel=1e-3)      # Var z = 1.00 (docs), unit 5 m
    assert strong["gps_noise_rms_m"] == pytest.approx(30.0, rel=1e-3)
    # quantiles of |z| from scipy's beta prime: |z| = X (v T)^(1/k)
    k, v = 0.2, 40.0
    x = math.sqrt(0.22 * math.gamma(1 / k) / math.gamma(3 / k))
    for key, q in (("gps_noise_median_m", 0.5), ("gps_noise_p99_m", 0.99)):
        expected = 30.0 * x * (v * stats.betaprime(1 / k, v).ppf(q)) ** (1 / k)
        assert strong[key] == pytest.approx(expected, rel=1e-6)
    # Weibull mean A Gamma(1 + 1/c); mean drift speed by Monte Carlo over the Horns Rev rose
    assert paper["wind_mean_speed_mps"] == pytest.approx(10.97 * math.gamma(1 + 1 / 2.29), rel=1e-12)
    speed, direction = wind(400_000, np.random.default_rng(0), scale=10.97, shape=2.29,
                            rose=cfg.noise.wind_rose)
    mean_v = np.array([(-speed * np.sin(direction)).mean(), (-speed * np.cos(direction)).mean()])
    assert strong["wind_mean_drift_speed_mps"] == pytest.approx(float(np.hypot(*mean_v)), rel=0.02)
    assert paper["wind_mean_drift_speed_mps"] == pytest.approx(0.1 * float(np.hypot(*mean_v)), rel=0.02)
    assert paper["wind_mean_drift_speed_mps"] == pytest.approx(0.26, abs=0.01)   # docs: 2.6 m/s x 0.1


def test_registry_knows_the_papers_models_and_rejects_unknown_names():
    assert NOISE_MODELS["generalized_cauchy"].kind == "state"
    assert NOISE_MODELS["weibull_rose"].kind == "action"
    cfg = load_env_config(DEFAULT)
    with pytest.raises(ConfigError, match=r"env\.noise\.state_model.*generalized_cauchy"):
        replace(cfg.noise, "env.noise", state_model="laplace")
    with pytest.raises(ConfigError, match=r"env\.noise\.action_model"):
        replace(cfg.noise, "env.noise", action_model="generalized_cauchy")   # a state model
    with pytest.raises(ValueError, match="already registered"):
        register_noise_model(NOISE_MODELS["weibull_rose"])
    densities = NOISE_MODELS["generalized_cauchy"].density(cfg.noise)
    f, (lo, hi) = densities["gps_error_m"]
    grid = np.linspace(lo, hi, 20001)
    assert float(np.trapezoid(f(grid), grid)) > 0.97     # mass within +-3 RMS, in metres


def test_a_new_noise_model_is_one_registration():
    """A constant GPS offset and a constant east wind, registered here only: the env uses them as is."""
    def offset(noise, rng, steps, n_uavs):
        return np.broadcast_to([7.0, -3.0], (steps + 1, n_uavs, 2)).copy()

    def east(noise, rng, steps, n_uavs):
        return np.broadcast_to([2.0, 0.0], (steps, 2)).copy()

    models = [NoiseModel("test_offset", "state", offset, lambda n: {"test_offset_m": 7.0}, lambda n: {}),
              NoiseModel("test_east", "action", east, lambda n: {"test_east_mps": 2.0}, lambda n: {})]
    try:
        for m in models:
            register_noise_model(m)
        cfg = _short(load_env_config(DEFAULT), 50.0)
        cfg = replace(cfg, "env", noise=replace(cfg.noise, "env.noise", state_model="test_offset",
                                                action_model="test_east"))
        gps, winds, _ = _gps_and_wind(with_noise(cfg, "dual"), [1, 2])
        np.testing.assert_array_equal(gps[..., 0], 7.0)
        np.testing.assert_array_equal(gps[..., 1], -3.0)
        np.testing.assert_array_equal(winds, np.broadcast_to([2.0, 0.0], winds.shape))
        figures = noise_figures(cfg.noise)
        assert figures["test_offset_m"] == 7.0 and figures["state_noise_model"] == "test_offset"
        assert noise_model("test_east", "action") is models[1]
    finally:
        for m in models:
            NOISE_MODELS.pop(m.name, None)


def test_fly_to_targets_reproduces_the_static_placement_and_noise_hurts_open_loop():
    cfg = _short(load_env_config(DEFAULT), 600.0)
    seeds = [21, 22, 23, 24]
    ref = placement_reference(cfg, seeds, "kmeans")
    env = MobileAccessEnv(cfg, len(seeds))
    info = env.reset(episode_seeds=seeds).info
    hover = evaluate_placement(cfg, ref["uav_xy"], info.user_xy, info.requested_rate_mbps, info.traffic_class)
    ideal = {}
    for feedback in (True, False):
        out = fly_to_targets(with_noise(cfg, "none"), seeds, ref["uav_xy"], feedback=feedback,
                             start="targets")
        np.testing.assert_allclose(out["support_rate"], hover["support_rate"], rtol=1e-12)
        np.testing.assert_allclose(out["reward"], hover["reward"], rtol=1e-12)
        ideal[feedback] = fly_to_targets(with_noise(cfg, "none"), seeds, ref["uav_xy"], feedback=feedback)
    np.testing.assert_array_equal(ideal[True]["support_rate"], ideal[False]["support_rate"])
    strong = with_noise(cfg, "dual", "strong")
    open_loop = fly_to_targets(strong, seeds, ref["uav_xy"], feedback=False)["support_rate"].mean()
    closed = fly_to_targets(strong, seeds, ref["uav_xy"], feedback=True)["support_rate"].mean()
    assert open_loop < closed <= ideal[True]["support_rate"].mean() + 0.02
    with pytest.raises(ValueError, match="start_xy"):
        env.reset(episode_seeds=seeds, start_xy=np.full((4, 2), -5.0))
