"""The modes of a fleet run's episodes (their seeds: qmacn_ros.seeding.fleet_episode_seed)."""

from __future__ import annotations

TRAINING = "training"
INFERENCE = "inference"


def mode_of(episode: int, training_episodes: int) -> str:
    """Training for the first ``training_episodes`` episodes, inference afterwards (Algorithm 1)."""
    return TRAINING if episode < training_episodes else INFERENCE
