"""The effects :class:`qmacn_ros.fleet.sim_loop.SimLoop` returns, in order, for the sim node to carry out.

Besides these, a loop returns :class:`qmacn_ros.fleet.effects.Log` entries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qmacn_ros.env import StepOutput
from qmacn_ros.env.episode_metrics import EpisodeRecord


@dataclass(frozen=True)
class OpenStep:
    """Publish every UAV's observation of ``(episode, step)``."""

    episode: int
    step: int
    observations: np.ndarray  # (M, obs_dim) raw
    alive: np.ndarray  # (M,) bool
    explore: bool
    epsilon: float


@dataclass(frozen=True)
class Views:
    """Publish the UAV and user states (and markers) of ``(episode, step)`` from ``out``."""

    episode: int
    step: int
    out: StepOutput


@dataclass(frozen=True)
class ExperienceOut:
    episode: int
    step: int
    state: np.ndarray
    observations: np.ndarray
    actions: np.ndarray
    reward: float
    next_state: np.ndarray
    next_observations: np.ndarray
    terminated: bool  # every battery empty (absorbing)
    truncated: bool   # the time limit (the env's or the sim's episode length) cut the episode here


@dataclass(frozen=True)
class MetricsOut:
    summary: EpisodeRecord


@dataclass(frozen=True)
class Finish:
    code: int
