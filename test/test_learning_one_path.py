"""One learning path: the same profile, algorithm and seed give the same initial actors offline and on the
fleet; action selection is one function for a batch and for one observation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from qmacn_ros.env import N_ACTIONS
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import _Run
from qmacn_ros.fleet.policy import AgentPolicy
from qmacn_ros.interface.parameters import checksum
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning import ALGORITHMS, act, build_networks, select_actions
from qmacn_ros.learning.algorithms import NetworkSizes

ROOT = Path(__file__).resolve().parents[1]


def flat(network: torch.nn.Module) -> np.ndarray:
    return network.get_flat_parameters().detach().numpy()


@pytest.mark.parametrize("algo", ["qmacn", "cmarl"])
def test_offline_run_and_fleet_start_from_the_same_actors(tmp_path: Path, algo: str) -> None:
    """The learner node builds with build_networks from the profile's env sizes, each agent its version 0
    with AgentPolicy: both equal the offline run's networks of the same algorithm and seed."""
    project = load_config(ROOT / "config" / "default.yaml")
    env = project.env
    fleet_sizes = NetworkSizes(env.world.n_uavs, env.obs_dim, env.state_dim, N_ACTIONS)  # the learner's
    for seed in (0, 7):
        offline = _Run(project, RunSpec(algo, algo, "none", seed, 10), tmp_path)
        assert offline.sizes == fleet_sizes
        actors, critic = build_networks(algo, project.actor, project.critic, project.training, fleet_sizes,
                                        seed)
        for m, actor in enumerate(offline.actors):
            agent = AgentPolicy(project, algo, seed, m).actor
            assert agent.architecture() == actor.architecture() == actors[m].architecture()
            a, b, c = flat(actor), flat(agent), flat(actors[m])
            assert np.array_equal(a, b) and np.array_equal(a, c) and checksum(a) == checksum(b) == checksum(c)
        assert np.array_equal(flat(offline.learner.critic), flat(critic))
    other = _Run(project, RunSpec(algo, algo, "none", 1, 10), tmp_path)
    assert not np.array_equal(flat(other.actors[0]), flat(offline.actors[0]))
    assert not np.array_equal(flat(offline.actors[0]), flat(offline.actors[1]))  # one seed per network


def test_building_networks_leaves_the_global_rng_alone() -> None:
    project = load_config(ROOT / "config" / "default.yaml")
    sizes = NetworkSizes(4, 7, 200, 5)
    for algo in ALGORITHMS:
        torch.manual_seed(123)
        expected = torch.rand(3)
        torch.manual_seed(123)
        actors, critic = build_networks(algo, project.actor, project.critic, project.training, sizes, seed=5)
        assert torch.equal(torch.rand(3), expected)
        again = build_networks(algo, project.actor, project.critic, project.training, sizes, seed=5)
        for x, y in zip([*actors, critic], [*again[0], again[1]], strict=True):
            assert all(torch.equal(p, q) for p, q in zip(x.parameters(), y.parameters(), strict=True))
            assert x.architecture() == y.architecture()


def test_single_observation_choice_is_the_batched_one() -> None:
    probs = np.random.default_rng(0).dirichlet(np.ones(5), size=(6, 4))
    for selection in ("argmax", "sample"):
        batched = select_actions(probs, (6, 4), 0.3, np.random.default_rng(9), selection)
        rng = np.random.default_rng(9)
        # the same draws in the same order, one call per row: only the shape differs
        explore, sample, random = rng.random((6, 4)), rng.random((6, 4)), rng.integers(0, 5, (6, 4))
        for b in range(6):
            cdf = np.cumsum(probs[b], -1)
            pick = probs[b].argmax(-1) if selection == "argmax" else np.minimum(
                (cdf < sample[b, :, None] * cdf[:, -1:]).sum(-1), 4)
            assert np.array_equal(batched[b], np.where(explore[b] < 0.3, random[b], pick))
    actors = [torch.nn.Linear(7, 5) for _ in range(4)]
    obs = np.random.default_rng(1).random((3, 4, 7)).astype(np.float32)
    with torch.no_grad():
        p = np.stack([torch.softmax(actors[m](torch.from_numpy(obs[:, m])), -1).double().numpy()
                      for m in range(4)], axis=1)
    assert np.array_equal(act(actors, obs, 0.2, np.random.default_rng(4)),
                          select_actions(p, (3, 4), 0.2, np.random.default_rng(4)))
