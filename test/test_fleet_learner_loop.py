"""LearnerLoop, the learner's control loop, without ROS: ingest, train, publish, checkpoint, status."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from fleet_profile import N_UAVS, STEPS

from qmacn_ros.fleet.learner_loop import LearnerLoop, Log, PublishParameters, PublishStatus, SaveCheckpoint
from qmacn_ros.fleet.settings import LearnerSettings
from qmacn_ros.interface import parameters
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning.algorithms import NetworkSizes, build_networks
from qmacn_ros.learning.ctde import CTDELearner
from qmacn_ros.learning.replay import ReplayBuffer
from qmacn_ros.schema import ConfigError, build, load_yaml

N_USERS = 8
OBS_DIM = 2 + N_UAVS + 1
STATE_DIM = 2 * N_UAVS * N_USERS


def make_loop(profile, checkpoint="", boot=7, **overrides) -> LearnerLoop:
    values = dict(seed=5, checkpoint_path=str(checkpoint), publish_every_updates=1,
                  checkpoint_every_updates=1)
    values.update(overrides)
    s = build(LearnerSettings, values, "learner")
    p = load_config(profile)  # the networks as the learner node builds them (learning.algorithms)
    training = p.training.resolved(p.env, p.critic.beta)
    actors, critic = build_networks(s.algo, p.actor, p.critic, p.training,
                                    NetworkSizes(N_UAVS, OBS_DIM, STATE_DIM), s.seed)
    learner = CTDELearner(actors, critic, training)
    buffer = ReplayBuffer(training.buffer_capacity, STATE_DIM, N_UAVS, OBS_DIM, seed=s.seed, n_actions=5)
    return LearnerLoop(learner, buffer, training, s, p.env, load_yaml(profile), boot, s.algo)


def transition(episode, step, truncated=False, terminated=False, seed=0):
    rng = np.random.default_rng((episode, step, seed))
    return SimpleNamespace(
        episode=episode, step=step, state=rng.uniform(0, 1, STATE_DIM),
        observations=rng.uniform(0, 1000, (N_UAVS, OBS_DIM)), actions=rng.integers(0, 5, N_UAVS),
        reward=float(rng.normal()), next_state=rng.uniform(0, 1, STATE_DIM),
        next_observations=rng.uniform(0, 1000, (N_UAVS, OBS_DIM)), terminated=terminated, truncated=truncated)


def episode(loop, e):
    fx = []
    for k in range(STEPS):
        fx = loop.on_transition(transition(e, k, truncated=k == STEPS - 1))
        if k < STEPS - 1:
            assert fx == []  # nothing happens within an episode
    return fx


def kinds(effects):
    return [type(e).__name__ for e in effects]


def test_start_publishes_version_one_of_every_actor_then_the_status(profile):
    loop = make_loop(profile)
    fx = loop.start()
    assert kinds(fx) == ["PublishParameters", "PublishStatus"]
    assert fx[0].version == 1 and [p.uav_id for p in fx[0].packets] == list(range(N_UAVS))
    for m, packet in enumerate(fx[0].packets):
        assert np.array_equal(packet.values, loop.learner.actors[m].get_flat_parameters().numpy())
        assert packet.checksum == parameters.checksum(packet.values)
    assert fx[1].status == loop.status().status and fx[1].status.encode() == [7, 0, 1]


def test_training_cadence_publish_checkpoint_and_status(profile, tmp_path):
    loop = make_loop(profile, tmp_path / "l.pt", publish_every_updates=2, checkpoint_every_updates=2)
    loop.start()
    fx = episode(loop, 0)  # 4 transitions = learning_starts: trains (1 update per episode)
    assert kinds(fx) == ["Log", "PublishStatus"]
    assert loop.learner.updates == 1 and loop.version == 1  # K = 2: not published yet
    assert fx[1].status.episodes_through == 1 and not (tmp_path / "l.pt").exists()
    before = loop.learner.actors[0].get_flat_parameters().clone()
    fx = episode(loop, 1)
    assert kinds(fx) == ["PublishParameters", "Log", "PublishStatus", "SaveCheckpoint"]
    assert fx[0].version == 2 and "published v2" in fx[1].text
    assert not np.array_equal(fx[0].packets[0].values, before.numpy())  # the values of that moment
    assert fx[2].status.encode() == [7, 2, 2]
    assert loop.save() == tmp_path / "l.pt" and not loop.dirty
    assert loop.experiences == 2 * STEPS and loop.episodes == 2 and len(loop.buffer) == 2 * STEPS


def test_before_learning_starts_the_buffer_is_checkpointed(profile, tmp_path):
    loop = make_loop(profile, tmp_path / "l.pt")
    fx = loop.on_transition(transition(0, 0, truncated=True))  # one transition < learning_starts (4)
    assert kinds(fx) == ["Log", "PublishStatus", "SaveCheckpoint"] and "not training yet" in fx[0].text
    assert loop.learner.updates == 0 and fx[1].status.episodes_through == 1
    fx = make_loop(profile).on_transition(transition(0, 0, truncated=True))
    assert kinds(fx) == ["Log", "PublishStatus"]


def test_a_new_run_resets_the_episode_count_and_terminal_means_no_bootstrap(profile):
    loop = make_loop(profile)
    episode(loop, 0)
    episode(loop, 1)
    assert loop.episodes_through == 2
    loop.on_transition(transition(0, 0))  # (0, 0): the sim started a new run
    assert loop.episodes_through == 0
    loop.on_transition(transition(0, 1, terminated=True))
    assert loop.episodes_through == 1


def test_resume_restores_progress_and_a_bad_checkpoint_is_a_config_error(profile, tmp_path):
    loop = make_loop(profile, tmp_path / "l.pt")
    loop.start()
    for e in range(3):
        episode(loop, e)
    loop.save()
    resumed = make_loop(profile, tmp_path / "l.pt", boot=8)
    fx = resumed.resume_if_possible()
    assert kinds(fx) == ["Log"] and "episodes < 3 ingested" in fx[0].text
    assert (resumed.version, resumed.experiences, resumed.episodes, resumed.episodes_through) == (
        loop.version, loop.experiences, loop.episodes, 3)
    assert resumed.learner.updates == loop.learner.updates and len(resumed.buffer) == len(loop.buffer)
    assert resumed.start()[0].version == loop.version + 1  # versions keep increasing
    assert make_loop(profile, tmp_path / "none.pt").resume_if_possible() == []
    assert make_loop(profile, tmp_path / "l.pt", resume=False).resume_if_possible() == []
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match=r"learner\.checkpoint_path"):
        make_loop(profile, tmp_path / "bad.pt").resume_if_possible()
    with pytest.raises(ConfigError, match="it is a qmacn checkpoint, this learner trains cmarl"):
        make_loop(profile, tmp_path / "l.pt", algo="cmarl").resume_if_possible()


def test_a_cmarl_learner_trains_and_publishes_its_mlp_actors(profile, tmp_path):
    loop = make_loop(profile, tmp_path / "c.pt", algo="cmarl")
    fx = loop.start()
    assert all(p.architecture.startswith("mlp-actor:") for p in fx[0].packets)
    for e in range(2):
        fx = episode(loop, e)
    published = [e for e in fx if isinstance(e, PublishParameters)]
    assert loop.learner.updates >= 1 and published and published[-1].version == loop.version
    for m, packet in enumerate(published[-1].packets):
        assert np.array_equal(packet.values, loop.learner.actors[m].get_flat_parameters().numpy())
    loop.save()
    resumed = make_loop(profile, tmp_path / "c.pt", algo="cmarl")
    assert kinds(resumed.resume_if_possible()) == ["Log"] and resumed.version == loop.version


def test_an_agent_ahead_of_a_restarted_learner_is_overtaken(profile):
    loop = make_loop(profile)
    loop.start()
    assert loop.on_agent_version(1) == [] and loop.on_agent_version(0) == []
    fx = loop.on_agent_version(9)  # the learner restarted from an older checkpoint (or none)
    assert kinds(fx) == ["Log", "PublishParameters", "PublishStatus"] and fx[0].level == "warning"
    assert fx[1].version == 10 and loop.version == 10 and fx[2].status.version == 10
    assert isinstance(fx[0], Log) and isinstance(fx[1], PublishParameters)
    assert isinstance(fx[2], PublishStatus)
    assert SaveCheckpoint() == SaveCheckpoint()


def test_the_experience_order_survives_a_restart_in_the_same_run_only(profile, tmp_path):
    """A learner resumed in the same run takes none of the run's experiences up to its checkpoint again
    (a replay of them after the restart); in a new run (another run.id) it starts a fresh order."""
    ckpt = tmp_path / "learner.pt"
    loop = make_loop(profile, ckpt)
    loop.run_id = 9
    loop.order.accept((77, 0, 5))  # the sim's (boot, episode, step) of the last experience taken
    loop.save()
    same = make_loop(profile, ckpt)
    same.run_id = 9
    same.resume_if_possible()
    assert same.order.last == (77, 0, 5)
    assert not same.order.accepts((77, 0, 5)) and not same.order.accepts((77, 0, 0))
    assert same.order.accepts((77, 0, 6))
    other = make_loop(profile, ckpt)
    other.run_id = 10
    other.resume_if_possible()
    assert other.order.last is None and other.version == same.version  # the rest resumes alike
