"""AgentPolicy, the agent's actor without ROS (#10 item 2): it flies whatever architecture the learner's
packets name, rejects one it cannot build (counted by reason, logged at a rate limit), and its action
choice is the batched one of the offline rollout."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from fleet_profile import N_UAVS, write_small_profile

from qmacn_ros.fleet import packing
from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.policy import AgentPolicy, choose
from qmacn_ros.interface import parameters
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning.actions import act, action_probabilities
from qmacn_ros.learning.algorithms import NetworkSizes, build_networks


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    return load_config(write_small_profile(tmp_path_factory.mktemp("profile") / "small.yaml"))


def learner_actors(project, algo: str, seed: int = 11) -> list:
    """The actors a learner of ``algo`` builds (another seed than the agents': other values)."""
    env = project.env
    sizes = NetworkSizes(env.world.n_uavs, env.obs_dim, env.state_dim)
    return build_networks(algo, project.actor, project.critic, project.training, sizes, seed)[0]


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def make(project, algo="qmacn", uav=1):
    lines: list[str] = []
    clock = Clock()
    policy = AgentPolicy(project, algo, 5, uav, drops=DropCounter(), log=lines.append, clock=clock)
    return policy, lines, clock


@pytest.mark.parametrize(("start", "other"), [("qmacn", "cmarl"), ("cmarl", "qmacn")])
def test_a_packet_of_another_buildable_architecture_switches_the_actor(project, start, other):
    policy, lines, _ = make(project, start)
    first = policy.architecture
    assert first.startswith("quantum-actor:" if start == "qmacn" else "mlp-actor:")
    theirs = learner_actors(project, other)[1]
    assert theirs.architecture() != first
    assert policy.offer(packing.pack(theirs, 1, version=3))
    assert policy.newest_version == 3 and policy.version == 0 and policy.architecture == first  # staged only
    line = policy.swap()
    assert policy.version == 3 and policy.architecture == theirs.architecture()
    assert f"architecture {theirs.architecture()} (was {first})" in line
    np.testing.assert_array_equal(policy.actor.get_flat_parameters().numpy(),
                                  theirs.get_flat_parameters().numpy())
    x = np.random.default_rng(0).random(project.env.obs_dim).astype(np.float32)
    assert np.allclose(choose(policy.actor, x, 0.0, np.random.default_rng(1)).probabilities,
                       choose(theirs, x, 0.0, np.random.default_rng(1)).probabilities, atol=1e-6)
    # and back: a packet of the first architecture again
    mine = learner_actors(project, start)[1]
    assert policy.offer(packing.pack(mine, 1, version=4)) and policy.swap()
    assert policy.architecture == first and policy.drops.total == 0 and lines == []


def test_an_architecture_it_cannot_build_is_dropped_counted_and_logged_at_a_rate_limit(project):
    policy, lines, clock = make(project)
    before = policy.actor.get_flat_parameters().numpy().copy()
    good = packing.pack(learner_actors(project, "qmacn")[1], 1, version=2)
    alien = dataclasses.replace(good, architecture="quantum-actor:qubits=9,layers=7")
    assert not policy.offer(alien)
    assert policy.drops.as_dict() == {parameters.WRONG_ARCHITECTURE: 1}
    (line,) = lines
    assert line.startswith("dropped parameters v2 for UAV 1: param_architecture: names the architecture "
                           "'quantum-actor:qubits=9,layers=7', which this agent cannot build")
    buildable = policy.buildable()
    assert sorted(a.split(":")[0] for a in buildable) == ["mlp-actor", "mlp-bounded-actor", "quantum-actor"]
    for architecture, algos in buildable.items():
        assert f"{architecture!r} ({', '.join(algos)})" in line
    assert "(1 so far)" in line
    clock.t = 0.5
    assert not policy.offer(alien) and len(lines) == 1  # within a second: counted, not logged
    clock.t = 1.5
    assert not policy.offer(alien)
    assert policy.drops[parameters.WRONG_ARCHITECTURE] == 3 and len(lines) == 2
    assert "(3 so far) (+1 more rejections not logged)" in lines[1]
    # nothing was staged: the agent flies what it had; a good packet still goes through
    assert policy.staged is None and policy.swap() is None
    np.testing.assert_array_equal(policy.actor.get_flat_parameters().numpy(), before)
    assert policy.offer(good) and policy.swap() and policy.version == 2


def test_the_other_reasons_are_counted_per_reason(project):
    policy, lines, clock = make(project, "cmarl")
    actor = learner_actors(project, "cmarl")[1]
    assert policy.offer(packing.pack(actor, 1, version=5))
    old = packing.pack(actor, 1, version=5)
    bad_crc = dataclasses.replace(packing.pack(actor, 1, version=6), checksum=1)
    other_uav = packing.pack(learner_actors(project, "cmarl")[2], 2, version=7)
    for i, packet in enumerate((old, bad_crc, other_uav)):
        clock.t = 2.0 * i
        assert not policy.offer(packet)
    assert policy.drops.as_dict() == {parameters.OLD_VERSION: 1, parameters.WRONG_CHECKSUM: 1,
                                      parameters.WRONG_UAV: 1}
    assert len(lines) == 3 and "param_old_version: have v5" in lines[0]
    assert policy.newest_version == 5


def test_version_zero_is_the_learners_initial_actor(project):
    for algo in ("qmacn", "cmarl"):
        learner = learner_actors(project, algo, seed=5)
        for m in range(N_UAVS):
            agent = AgentPolicy(project, algo, 5, m).actor
            np.testing.assert_array_equal(agent.get_flat_parameters().numpy(),
                                          learner[m].get_flat_parameters().numpy())


@pytest.mark.parametrize("algo", ["qmacn", "cmarl"])
@pytest.mark.parametrize("selection", ["argmax", "sample"])
def test_choose_is_the_batched_choice_for_one_observation(project, algo, selection):
    """The agent's choice and the offline rollout's act() draw the same numbers: the same actions."""
    actor = AgentPolicy(project, algo, 5, 0).actor
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    xs = np.random.default_rng(4).random((40, project.env.obs_dim)).astype(np.float32)
    for x in xs:
        c = choose(actor, x, 0.4, rng_a, selection)
        assert c.action == int(act([actor], x.reshape(1, 1, -1), 0.4, rng_b, selection)[0, 0])
        batched = action_probabilities([actor], torch.from_numpy(x).reshape(1, 1, -1))[0, 0]
        np.testing.assert_allclose(c.probabilities, batched, atol=1e-6)
        assert c.probabilities.shape == (5,) and abs(c.probabilities.sum() - 1.0) < 1e-6


def test_shots_sample_like_a_qpu_on_the_agents_own_seeded_rng(project):
    """fleet.sh --shots S: the quantum actor's expectations come from S bitstrings per decision, so the
    logits beta_a <O> lie on the grid beta_a (2k/S - 1); the same seed and UAV draw the same shots."""
    from qmacn_ros.fleet.policy import probabilities

    shots, beta = 64, project.actor.beta
    a = AgentPolicy(project, "qmacn", 5, 1, shots=shots)
    b = AgentPolicy(project, "qmacn", 5, 1, shots=shots)
    exact = AgentPolicy(project, "qmacn", 5, 1)
    assert a.actor.config.shots == shots and a.shots_text == "64 shots per decision"
    assert exact.shots_text == "exact expectations"
    rng = np.random.default_rng(0)
    xs = rng.uniform(-1, 1, (20, project.env.obs_dim))
    pa = np.array([probabilities(a.actor, x) for x in xs])
    pb = np.array([probabilities(b.actor, x) for x in xs])
    pe = np.array([probabilities(exact.actor, x) for x in xs])
    np.testing.assert_array_equal(pa, pb)                       # seeded: reproducible
    assert not np.allclose(pa, pe, atol=1e-3)                   # sampled, not exact
    np.testing.assert_allclose(pa.mean(0), pe.mean(0), atol=0.1)  # but estimates of the same policy
    # log-probability differences / beta are differences of <O> estimates: multiples of 2 / S
    steps = (np.log(pa) - np.log(pa[:, :1])) / beta * shots / 2
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-3)
    other = AgentPolicy(project, "qmacn", 5, 2, shots=shots)   # another UAV: its own stream
    assert not np.array_equal(pa, np.array([probabilities(other.actor, x) for x in xs]))


def test_shots_are_refused_for_classical_actors(project):
    from qmacn_ros.schema import ConfigError

    with pytest.raises(ConfigError, match=r"agent\.shots: applies to quantum actors"):
        AgentPolicy(project, "cmarl", 5, 1, shots=64)
