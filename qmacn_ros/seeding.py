"""Every seed derivation of the project, in one place.

* :func:`derive_seed` gives the independent random streams of an offline run, ``derive_seed(seed, tag,
  index)`` with the tags below (episodes, epsilon-greedy actions, mini-batch sampling, evaluation).
* :func:`fleet_episode_seed` gives the fleet's episodes the offline run's: its training episodes are the
  offline run's training episodes, its inference episodes the offline evaluation's, so a fleet run and an
  offline run with the same seed play the same episodes (and, greedy with one policy, give the same
  per-episode metrics); :func:`agent_action_seed` and :func:`learner_update_seed` seed the fleet's
  agents' exploration and the learner node's mini-batch sampling.
* :func:`network_seed` gives the torch seed of network ``index`` of a fleet (actor m: index m, the
  critic: index M), so that the learner node, the agents and the offline trainer build the same
  initial networks from the same run seed; :func:`seeded` applies it without touching the global torch
  RNG.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch

# Tags of the independent random streams of a run (derive_seed(seed, tag, index)).
TRAIN_EPISODE, ACTION, UPDATE, EVAL_EPISODE, EVAL_ACTION = 1, 2, 3, 4, 5
# Tags of the fleet's own streams (one process per agent, one learner node), apart from the offline ones.
AGENT_ACTION, LEARNER_UPDATE, AGENT_SHOTS = 6, 7, 8
_NETWORK_TAG = 0x51AC


def derive_seed(*key: int) -> int:
    """A 63-bit seed that is a pure function of the integers ``key``."""
    return int(np.random.SeedSequence([int(k) for k in key]).generate_state(2, np.uint64)[0] >> np.uint64(1))


def fleet_episode_seed(seed: int, episode: int, training_episodes: int) -> int:
    """The episode seed of fleet episode ``episode`` (training for the first ``training_episodes``):
    the offline run's training episode e, then its evaluation episode e - training_episodes."""
    if episode < training_episodes:
        return derive_seed(seed, TRAIN_EPISODE, episode)
    return derive_seed(seed, EVAL_EPISODE, episode - training_episodes)


def agent_action_seed(seed: int, uav_id: int) -> int:
    """The seed of agent ``uav_id``'s exploration draws (epsilon-greedy, sampled actions) in a fleet run."""
    return derive_seed(seed, AGENT_ACTION, uav_id)


def agent_shot_seed(seed: int, uav_id: int) -> int:
    """The seed of agent ``uav_id``'s shot sampling (its actor's expectations from S bitstrings)."""
    return derive_seed(seed, AGENT_SHOTS, uav_id)


def learner_update_seed(seed: int) -> int:
    """The seed of the learner node's mini-batch sampling in a fleet run."""
    return derive_seed(seed, LEARNER_UPDATE)


def network_seed(seed: int, index: int) -> int:
    """The torch seed of network ``index`` (actor m = m, critic = M) of the run ``seed``."""
    state = np.random.SeedSequence((int(seed), int(index), _NETWORK_TAG)).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


@contextmanager
def seeded(torch_seed: int) -> Iterator[None]:
    """Run the block on torch's CPU RNG seeded with ``torch_seed``; the global RNG state is restored."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(torch_seed)
        yield


__all__ = ["ACTION", "AGENT_ACTION", "AGENT_SHOTS", "EVAL_ACTION", "EVAL_EPISODE", "LEARNER_UPDATE",
           "TRAIN_EPISODE", "UPDATE", "agent_action_seed", "agent_shot_seed", "derive_seed",
           "fleet_episode_seed", "learner_update_seed", "network_seed", "seeded"]
