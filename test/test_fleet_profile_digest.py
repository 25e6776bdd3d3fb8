"""The environment digest: the sim's observations and experiences and the learner's parameter packets carry
it, and an agent or learner started with another profile drops them (counted) instead of normalising them
with the wrong scales."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from fleet_profile import write_small_profile

from qmacn_ros.env.config import EnvConfig, build_env_config, load_env_config, with_noise
from qmacn_ros.interface.malformed import PROFILE_MISMATCH, MalformedError, check_env_digest
from qmacn_ros.interface.profile import env_digest

ROOT = Path(__file__).resolve().parents[1]


def _other_profile(path: Path) -> Path:
    """The small profile with another observation range: same sizes, other normalisation."""
    write_small_profile(path)
    data = yaml.safe_load(path.read_text())
    data["env"]["world"]["observation_range_m"] = 900.0
    path.write_text(yaml.safe_dump(data))
    return path


def test_digest_is_short_stable_and_tells_profiles_apart():
    digest = env_digest(EnvConfig())
    assert len(digest) == 16 and int(digest, 16) >= 0
    assert env_digest(load_env_config(ROOT / "config" / "default.yaml")) == digest  # = EnvConfig()
    assert env_digest(build_env_config({})) == digest
    others = {env_digest(load_env_config(ROOT / "config" / "paper.yaml")),
              env_digest(with_noise(EnvConfig(), "dual")),
              env_digest(build_env_config({"world": {"observation_range_m": 900.0}})),
              env_digest(build_env_config({"uav": {"battery_v": 15.0}}))}
    assert digest not in others and len(others) == 4


def test_check_env_digest_rejects_another_digest_loudly():
    check_env_digest("abc", "abc", "observation (0, 0)")
    for received in ("abd", ""):
        with pytest.raises(MalformedError) as info:
            check_env_digest(received, "abc", "observation (0, 1)")
        assert info.value.reason == PROFILE_MISMATCH
        assert "abc" in str(info.value) and "different profile than the sim" in str(info.value)
    with pytest.raises(MalformedError) as info:
        check_env_digest("x", "abc", "parameters v3", "param_profile")
    assert info.value.reason == "param_profile"


def test_messages_of_another_profile_are_rejected_by_the_parsers():
    pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")
    import numpy as np
    from builtin_interfaces.msg import Time

    from qmacn_ros.interface import parameters
    from qmacn_ros.nodes import convert

    obs = convert.observation_msg(Time(), 0, 1, 2, np.ones(7), True, False, 0.0, env_digest="aaaa")
    assert convert.parse_observation(obs, 2, 7, "aaaa").shape == (7,)
    assert convert.parse_observation(obs, 2, 7).shape == (7,)  # no digest given: not checked
    exp = convert.experience_msg(Time(), 0, 1, np.ones(4), np.ones((2, 5)), np.array([0, 1]), 0.5, np.ones(4),
                                 np.ones((2, 5)), False, False, env_digest="aaaa")
    assert convert.parse_experience(exp, 2, 5, 4, 5, "aaaa").reward == 0.5
    values = np.ones(3, np.float32)
    packet = parameters.ParameterPacket(1, 0, "arch", values, parameters.Layout(("w",), ((3,),)),
                                        parameters.checksum(values), "aaaa")
    msg = convert.parameters_msg(Time(), packet)
    parsed = convert.parse_parameters(msg, "aaaa")
    assert (parsed.version, parsed.env_digest, parsed.checksum) == (1, "aaaa", packet.checksum)
    for parse, reason in ((lambda d: convert.parse_observation(obs, 2, 7, d), PROFILE_MISMATCH),
                          (lambda d: convert.parse_experience(exp, 2, 5, 4, 5, d), PROFILE_MISMATCH),
                          (lambda d: convert.parse_parameters(msg, d), parameters.WRONG_PROFILE)):
        with pytest.raises(MalformedError) as info:
            parse("bbbb")
        assert info.value.reason == reason


@pytest.mark.slow  # an in-process fleet waiting out move timeouts: ~30 s
def test_a_fleet_member_with_another_profile_drops_the_data(ros, tmp_path):
    """sim, agents 0 and 1 on profile A; agent 2 and the learner on profile B (same sizes)."""
    pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")
    from fleet_helpers import make_agent, make_learner, make_sim

    from qmacn_ros.interface import parameters

    a, b = write_small_profile(tmp_path / "a.yaml"), _other_profile(tmp_path / "b.yaml")
    sim = make_sim(ros, a, training_episodes=1, inference_episodes=0, move_timeout_s=0.5)
    agents = [make_agent(ros, a, 0), make_agent(ros, a, 1), make_agent(ros, b, 2)]
    learner = make_learner(ros, b, tmp_path / "learner.pt")
    assert agents[0].digest != agents[2].digest == learner.loop.env_digest
    assert ros.spin_until(lambda: sim.finished, timeout_s=120.0)
    assert agents[2].drops[PROFILE_MISMATCH] > 0 and agents[2].answered == 0  # never acted on the sim's data
    assert all(ag.answered > 0 and ag.drops[parameters.WRONG_PROFILE] >= 1 and ag.newest_version == 0
               for ag in agents[:2])  # the learner's packets refused: they keep their initial parameters
    assert learner.drops[PROFILE_MISMATCH] > 0 and len(learner.buffer) == 0
    assert sim.statistics()["move_timeouts_per_uav"][2] > 0  # agent 2 never answered: its UAV hovered
