"""Episode bookkeeping shared by the sim node and its offline replays: seeds and modes."""

from __future__ import annotations

import numpy as np

TRAINING = "training"
INFERENCE = "inference"


def episode_seed(seed: int, episode: int) -> int:
    """The environment's episode seed of episode ``episode`` of a run seeded ``seed``."""
    state = np.random.SeedSequence((int(seed), int(episode))).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


def mode_of(episode: int, training_episodes: int) -> str:
    """Training for the first ``training_episodes`` episodes, inference afterwards (Algorithm 1)."""
    return TRAINING if episode < training_episodes else INFERENCE
