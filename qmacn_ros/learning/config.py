"""The ``training:`` section of a profile: CTDE hyper-parameters (paper Table "Experimental setup").

Every choice the paper leaves open is a field here; docs/training.md explains each default.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from qmacn_ros.env.bounds import reward_scale_for
from qmacn_ros.env.config import EnvConfig
from qmacn_ros.learning.critic_input import CriticInput
from qmacn_ros.schema import ConfigError, bounded


@dataclass(frozen=True)
class TrainingConfig:
    """CTDE training (paper section 5-B, Algorithm 1)."""

    buffer_capacity: int = bounded(50_000, ge=1, doc="|D|, replay buffer size (transitions)")
    batch_size: int = bounded(32, ge=1, doc="|B|, mini-batch size")
    gamma: float = bounded(0.98, ge=0.0, lt=1.0, doc="discount factor")
    reward_scale: float | Literal["auto"] = bounded(
        1.0, gt=0.0, doc="the critic learns V of reward_scale * r; auto: the return bound maps onto beta_c")
    lr_actor: float = bounded(1e-3, gt=0.0, doc="Adam learning rate of every actor")
    lr_critic: float = bounded(2.5e-4, gt=0.0, doc="Adam learning rate of the centralized critic")
    epsilon_init: float = bounded(0.275, ge=0.0, le=1.0)
    epsilon_min: float = bounded(0.01, ge=0.0, le=1.0)
    epsilon_decay: float = bounded(5e-5, ge=0.0, doc="subtracted from epsilon per decay unit")
    epsilon_decay_unit: Literal["step", "episode"] = "step"
    action_selection: Literal["argmax", "sample"] = "argmax"
    learning_starts: int = bounded(1_000, ge=1, doc="'D is full enough': transitions before training")
    updates_per_episode: int = bounded(1, ge=1, doc="update rounds (Alg. 1 lines 13-17) per episode")
    update_scheme: Literal["per_agent", "joint"] = "per_agent"
    critic_loss_reduction: Literal["mean", "sum"] = "mean"
    target_network: bool = False
    target_update_period: int = bounded(100, ge=1, doc="update rounds between hard target copies")
    grad_clip_norm: float = bounded(0.0, ge=0.0, doc="max gradient L2 norm per network; 0 = no clipping")
    bootstrap_on_truncation: bool = True
    parallel_episodes: int = bounded(8, ge=1, doc="episodes simulated side by side (batched env)")
    checkpoint_every: int = bounded(200, ge=1, doc="episodes between resume checkpoints")
    classical_hidden: int = bounded(0, ge=0, doc="CMARL hidden width; 0 = match the QNN parameter count")
    classical_hidden_layers: int = bounded(1, ge=1)
    torch_threads: int = bounded(1, ge=1, doc="torch intra-op threads per training process")
    #: what the centralized critic reads: the paper's full state (default) or a per-UAV summary of fixed
    #: size in N (learning/critic_input.py; docs/training.md "Critic input")
    critic_input: CriticInput = "full"
    critic_summary_bins: int = bounded(3, ge=1, le=16, doc="uav_summary: quality bins H per UAV")

    def __post_init__(self) -> None:
        if self.epsilon_min > self.epsilon_init:
            raise ConfigError("epsilon_min",
                              f"must be <= epsilon_init ({self.epsilon_init}), got {self.epsilon_min}")
        if self.learning_starts < self.batch_size:
            raise ConfigError("learning_starts", f"must be >= batch_size ({self.batch_size})")
        if self.learning_starts > self.buffer_capacity:
            raise ConfigError("learning_starts", f"must be <= buffer_capacity ({self.buffer_capacity})")

    def resolved(self, env: EnvConfig, critic_value_bound: float) -> TrainingConfig:
        """This config with ``reward_scale: auto`` replaced by its value for ``env``: the factor that maps
        the largest discounted return r_max / (1 - gamma) onto ``critic_value_bound`` (beta_c), so that
        the critic's range can hold every return (qmacn_ros.env.bounds; docs/training.md "Critic range")."""
        if self.reward_scale != "auto":
            return self
        scale = reward_scale_for(env, self.gamma, critic_value_bound)
        return dataclasses.replace(self, reward_scale=scale)

    def epsilon(self, episode: int, step: int, steps_per_episode: int) -> float:
        """Epsilon of step ``step`` (0-based) of episode ``episode`` (0-based): linear anneal, floored."""
        units = episode * steps_per_episode + step if self.epsilon_decay_unit == "step" else episode
        return max(self.epsilon_min, self.epsilon_init - self.epsilon_decay * units)
