"""EnvConfig validation (the key is named), the profiles, with_noise."""

import math
from pathlib import Path

import pytest

from qmacn_ros.env.config import EnvConfig, build_env_config, load_env_config, with_noise
from qmacn_ros.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(("data", "key"), [
    ({"channel": {"beamwidth_az_deg": 0}}, "env.channel.beamwidth_az_deg"),
    ({"world": {"altitude_m": 7000.0}}, "env.world.altitude_m"),            # above the service ceiling
    ({"uav": {"battery_v": -15.2}}, "env.uav.battery_v"),
    ({"uav": {"mass_kg": 0}}, "env.uav.mass_kg"),
    ({"world": {"width_m": math.nan}}, "env.world.width_m"),
    ({"world": {"n_uavs": 2.5}}, "env.world.n_uavs"),
    ({"world": {"n_uavs": True}}, "env.world.n_uavs"),
    ({"world": {"step_s": 7.0}}, "env.world.step_s"),                       # 1800 / 7 not whole
    ({"world": {"colour": "red"}}, "env.world.colour"),
    ({"wrold": {}}, "env.wrold"),
    ({"channel": {"mcs_rate_mbps": [1.0, 2.0]}}, "env.channel.mcs_rate_mbps"),
    ({"channel": {"mcs_sensitivity_dbm": [-60.0, -70.0], "mcs_rate_mbps": [1.0, 2.0]}},
     "env.channel.mcs_sensitivity_dbm"),
    ({"uav": {"initial_charge": [1.0, 0.5]}}, "env.uav.initial_charge"),
    ({"uav": {"initial_charge": [0.0, 0.5]}}, "env.uav.initial_charge"),
    ({"noise": {"wind_rose": [0.0, 0.0]}}, "env.noise.wind_rose"),
    ({"noise": {"wind_coupling": 1.5}}, "env.noise.wind_coupling"),
    ({"noise": {"gps_k": -0.2}}, "env.noise.gps_k"),
    ({"traffic": {"class_probabilities": [0.0, 0.0, 0.0]}}, "env.traffic.class_probabilities"),
    ({"reward": {"overlap_form": "overlap"}}, "env.reward.overlap_form"),
    ({"channel": {"tx_power_dbm": "24 dBm"}}, "env.channel.tx_power_dbm"),      # wrong type
    ({"channel": {"tx_power_dbm": -math.inf}}, "env.channel.tx_power_dbm"),     # zero power
    ({"channel": {"bandwidth_hz": -2.16e9}}, "env.channel.bandwidth_hz"),
    ({"channel": {"beamwidth_el_deg": 0.0}}, "env.channel.beamwidth_el_deg"),
    ({"channel": {"mcs_sensitivity_dbm": [-78.0, math.nan]}}, "env.channel.mcs_sensitivity_dbm[1]"),
    ({"channel": {"mcs_rate_mbps": [27.5, -385.0] + [1.0] * 10}}, "env.channel.mcs_rate_mbps"),
    ({"noise": {"state_noise": "yes"}}, "env.noise.state_noise"),
    ({"uav": {"rotor_solidity": 1.5}}, "env.uav.rotor_solidity"),
    ({"uav": {"battery_mah": -5870.0}}, "env.uav.battery_mah"),
    ({"world": {"altitude_m": 0.0}}, "env.world.altitude_m"),
    ({"world": {"altitude_m": 500.0}, "uav": {"service_ceiling_m": 400.0}}, "env.world.altitude_m"),
    ({"traffic": {"video_rate_mbps": [500.0, math.nan]}}, "env.traffic.video_rate_mbps[1]"),
])
def test_bad_values_are_rejected_with_the_key(data, key):
    with pytest.raises(ConfigError) as err:
        build_env_config(data)
    assert err.value.key == key, str(err.value)


def test_profiles_load():
    default = load_env_config(ROOT / "config" / "default.yaml")
    assert default == EnvConfig()
    paper = load_env_config(ROOT / "config" / "paper.yaml")
    assert (paper.world.width_m, paper.world.altitude_m) == (6000.0, 2500.0)
    assert paper.reward.overlap_form == "tau" and paper.noise.wind_coupling == 1.0
    for cfg in (paper, default):
        assert (cfg.world.n_uavs, cfg.world.n_users) == (4, 25)


def test_with_noise():
    cfg = EnvConfig()
    assert with_noise(cfg, "dual").noise_mode == "dual"
    assert with_noise(cfg, "state").noise.state_noise and not with_noise(cfg, "state").noise.action_noise
    assert with_noise(cfg, "action").noise_mode == "action"
    assert with_noise(with_noise(cfg, "dual"), "none") == cfg
    with pytest.raises(ConfigError, match="noise mode"):
        with_noise(cfg, "both")


def test_obs_and_state_dims_come_from_the_config():
    from qmacn_ros.env import MobileAccessEnv

    cfg = build_env_config({"world": {"n_uavs": 3, "n_users": 7}})
    assert (cfg.obs_dim, cfg.state_dim) == (2 + 3 + 1, 2 * 3 * 7)
    env = MobileAccessEnv(cfg, batch_size=2)
    out = env.reset(seed=0)
    assert (env.obs_dim, env.state_dim) == (cfg.obs_dim, cfg.state_dim)
    assert out.observations.shape == (2, 3, cfg.obs_dim) and out.state.shape == (2, cfg.state_dim)
