"""Malformed input reaching each node is dropped and counted, never a crash, never acted upon."""

from __future__ import annotations

import array

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh")
pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")

from fleet_helpers import N_UAVS, fleet_keys, make_agent, make_learner, make_sim  # noqa: E402
from qmacn_msgs.msg import ActorParameters, Experience, Move, Observation  # noqa: E402

from qmacn_ros.env.config import load_env_config  # noqa: E402
from qmacn_ros.fleet import auth, lockstep, packing, signing  # noqa: E402
from qmacn_ros.interface import parameters  # noqa: E402
from qmacn_ros.interface.cdr import SHAPE_LIMIT  # noqa: E402
from qmacn_ros.interface.malformed import PROFILE_MISMATCH  # noqa: E402
from qmacn_ros.interface.profile import env_digest  # noqa: E402
from qmacn_ros.nodes import convert, qos  # noqa: E402
from qmacn_ros.schema import ConfigError  # noqa: E402

OBS_DIM = 2 + N_UAVS + 1
N_USERS = 8
STATE_DIM = 2 * N_UAVS * N_USERS


# The taps below hold the fleet's keys (they test what passes authentication; test_fleet_auth_nodes
# tests what does not): moves signed with UAV m's key, the rest with the sim's and the learner's.
AGENT_SIGNERS = [auth.agent_auth(True, str(fleet_keys()), m) for m in range(8)]
SIM_SIGNER = auth.sim_auth(True, str(fleet_keys()), 8)
LEARNER_SIGNER = auth.learner_auth(True, str(fleet_keys()))


def test_sim_drops_bad_moves_and_waits_for_good_ones(ros, profile):
    sim = make_sim(ros, profile, startup_timeout_s=0.0, move_timeout_s=60.0, training_episodes=1)
    tap = ros.make_node("tap")
    pubs = [tap.create_publisher(Move, qos.move_topic(m), qos.move_qos()) for m in range(N_UAVS)]
    assert ros.spin_until(lambda: sim.loop.lockstep.key == (0, 0), timeout_s=10.0)
    assert ros.spin_until(lambda: all(sim.count_subscribers(qos.move_topic(m)) for m in range(N_UAVS)))

    def move(uav_id=0, episode=0, step=0, action=1, probs=(), topic=0):
        msg = Move(uav_id=uav_id, episode=episode, step=step, action=action,
                   action_probabilities=array.array("f", probs))
        pubs[topic].publish(AGENT_SIGNERS[uav_id].sign_move(msg) if uav_id < len(AGENT_SIGNERS) else msg)

    move(uav_id=9)
    move(action=5)
    move(step=1)
    move(episode=1)
    move(probs=[0.5, float("nan"), 0.5, 0.0, 0.0])
    move(probs=[1.0, 0.0])
    expected = {lockstep.UNKNOWN_UAV: 1, lockstep.ACTION_OUT_OF_RANGE: 1, lockstep.FUTURE_STEP: 2,
                convert.NOT_FINITE: 1, convert.WRONG_SIZE: 1}
    assert ros.spin_until(lambda: sim.drops.as_dict() == expected), sim.drops.as_dict()
    assert sim.loop.stats.steps_done == 0 and sim.loop.lockstep.missing() == (0, 1, 2)

    for m in range(N_UAVS):
        move(uav_id=m, topic=m, action=m + 1)
    assert ros.spin_until(lambda: sim.loop.stats.steps_done == 1)
    move(uav_id=0, step=0)  # the step is over: stale
    move(uav_id=1, step=1, action=2)
    move(uav_id=1, step=1, action=3)  # duplicate
    assert ros.spin_until(lambda: sim.drops[lockstep.STALE_STEP] == 1 and sim.drops[lockstep.DUPLICATE] == 1)
    assert sim.loop.lockstep.missing() == (0, 2)
    assert sim.loop.current.info.step[0] == 1


def test_agent_drops_bad_observations_and_parameters(ros, profile):
    agent = make_agent(ros, profile, 1)
    learner = make_learner(ros, profile)  # publishes v1 for every actor at start
    assert ros.spin_until(lambda: agent.newest_version == 1)
    tap = ros.make_node("tap")
    obs_pub = tap.create_publisher(Observation, qos.observation_topic(1), qos.observation_qos())
    par_pub = tap.create_publisher(ActorParameters, qos.ACTOR_PARAMETERS, qos.actor_parameters_qos(N_UAVS))
    assert ros.spin_until(lambda: obs_pub.get_subscription_count() and par_pub.get_subscription_count())
    good = np.array([1500.0, 1500.0, 0.0, -1.0, 300.0, 3e5])

    def obs(values=good, uav_id=1, step=0, explore=True, epsilon=0.1, digest=agent.digest):
        msg = convert.observation_msg(tap.get_clock().now().to_msg(), 0, step, uav_id, values, True, explore,
                                      epsilon, env_digest=digest)
        fresh = SIM_SIGNER.stamp()
        msg.signature = fresh + signing.hmac_tag(SIM_SIGNER.uav_keys[1],  # agent 1's key
                                                 signing.observation_bytes(msg, fresh))
        obs_pub.publish(msg)

    obs(uav_id=2)
    obs(values=good[:-1])
    obs(values=np.where(np.arange(6) == 2, np.nan, good))
    obs(epsilon=2.0)
    obs(digest="another profile")  # a sim started with another profile
    obs(digest="")
    expected = {convert.WRONG_UAV: 1, convert.WRONG_SIZE: 1, convert.NOT_FINITE: 1, convert.OUT_OF_RANGE: 1,
                PROFILE_MISMATCH: 2}
    assert ros.spin_until(lambda: agent.drops.as_dict() == expected), agent.drops.as_dict()
    assert agent.answered == 0
    obs(step=5)
    obs(step=3)  # older than the last answered
    assert ros.spin_until(lambda: agent.drops["stale_step"] == 1)
    assert agent.answered == 1

    assert agent.digest == learner.loop.env_digest == env_digest(load_env_config(profile))
    packet = packing.pack(learner.learner.actors[1], uav_id=1, version=7, env_digest=agent.digest)
    msg = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    bad_length = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    bad_length.values = array.array("f", packet.values[:-1].tobytes())
    bad_length.checksum = parameters.checksum(packet.values[:-1])
    bad_checksum = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    bad_checksum.checksum ^= 1
    bad_arch = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    bad_arch.architecture = "quantum-actor:qubits=9"
    bad_ranks = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    bad_ranks.ranks = array.array("B", [r + (i == 0) for i, r in enumerate(packet.layout.ranks)])
    extra_rank = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    extra_rank.ranks = array.array("B", [*packet.layout.ranks, 1])  # more tensors than the actor has: unread
    nan_values = packet.values.copy()
    nan_values[0] = np.nan
    bad_nan = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    bad_nan.values = array.array("f", nan_values.tobytes())
    bad_nan.checksum = parameters.checksum(nan_values)
    bad_profile = convert.parameters_msg(tap.get_clock().now().to_msg(), packet)
    bad_profile.env_digest = "another profile"  # a learner started with another profile
    reasons = [parameters.WRONG_LENGTH, parameters.WRONG_CHECKSUM, parameters.WRONG_ARCHITECTURE,
               parameters.WRONG_SHAPE, parameters.NOT_FINITE, parameters.WRONG_PROFILE, SHAPE_LIMIT]
    for bad, reason in zip((bad_length, bad_checksum, bad_arch, bad_ranks, bad_nan, bad_profile, extra_rank),
                           reasons, strict=True):
        par_pub.publish(LEARNER_SIGNER.sign_parameters(bad))  # one at a time: the topic keeps the last M
        assert ros.spin_until(lambda reason=reason: agent.drops[reason] == 1), (reason, agent.drops.as_dict())
    obs(step=6)
    assert ros.spin_until(lambda: agent.answered == 2)
    assert agent.version == 1  # old parameters kept
    par_pub.publish(LEARNER_SIGNER.sign_parameters(msg))
    assert ros.spin_until(lambda: agent.newest_version == 7)
    assert agent.version == 1  # staged, swapped in before the next answer
    obs(step=7)
    assert ros.spin_until(lambda: agent.answered == 3)
    assert agent.version == 7


def test_learner_drops_bad_experiences(ros, profile):
    learner = make_learner(ros, profile)
    tap = ros.make_node("tap")
    pub = tap.create_publisher(Experience, qos.EXPERIENCE, qos.experience_qos())
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    rng = np.random.default_rng(0)
    state = rng.random(STATE_DIM)
    observations = rng.random((N_UAVS, OBS_DIM)) * 100

    def exp(step=0, state=state, observations=observations, actions=(0, 1, 2), reward=0.5,
            digest=learner.loop.env_digest):
        pub.publish(SIM_SIGNER.sign_experience(convert.experience_msg(
            tap.get_clock().now().to_msg(), 0, step, state, observations, np.asarray(actions), reward, state,
            observations, False, False, env_digest=digest)))

    exp(state=state[:-1])
    exp(observations=observations[:2])
    exp(actions=(0, 1))
    exp(actions=(0, 9, 1))
    exp(reward=float("nan"))
    exp(state=np.where(np.arange(STATE_DIM) == 3, np.inf, state))
    exp(digest="another profile")  # a sim started with another profile
    expected = {convert.WRONG_SIZE: 3, convert.OUT_OF_RANGE: 1, convert.NOT_FINITE: 2, PROFILE_MISMATCH: 1}
    assert ros.spin_until(lambda: learner.drops.as_dict() == expected), learner.drops.as_dict()
    assert len(learner.buffer) == 0
    exp(step=2)
    exp(step=1)  # stale
    assert ros.spin_until(lambda: learner.drops["stale_step"] == 1)
    assert len(learner.buffer) == 1


def test_bad_parameter_value_is_a_clear_error(ros, profile):
    with pytest.raises(ConfigError, match=r"agent\.uav_id: must be < the profile's 3 UAVs"):
        make_agent(ros, profile, 3)
    with pytest.raises(ConfigError, match=r"sim\.move_timeout_s: must be > 0"):
        make_sim(ros, profile, move_timeout_s=-1.0)


def test_unusable_checkpoint_is_a_clear_error(ros, profile, tmp_path):
    bad = tmp_path / "learner.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match=r"learner\.checkpoint_path: cannot resume from .*learner\.pt"):
        make_learner(ros, profile, bad)
