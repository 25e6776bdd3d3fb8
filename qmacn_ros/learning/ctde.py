"""The CTDE actor-critic update (paper section 5-B, Eqs. (delta), (l_critic), (l_actor)).

The offline trainer (qmacn_ros.experiments) and the ROS learner node both run this class:

    learner = CTDELearner(actors, critic, training_config)
    losses = learner.update_from(buffer, rng)        # one round of Algorithm 1 lines 13-17

Action selection at execution is decentralized: actor m sees only its own observation o_m
(see :func:`act`).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from qmacn_ros.learning.actions import act
from qmacn_ros.learning.batched import BatchedLearner
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.replay import Batch, ReplayBuffer


class CTDELearner:
    """M actors pi_theta_m(a|o_m), one centralized critic V_phi(s), their Adam optimizers."""

    def __init__(self, actors: Sequence[nn.Module], critic: nn.Module, config: TrainingConfig) -> None:
        if len(actors) < 1:
            raise ValueError("CTDELearner needs at least one actor")
        if not isinstance(config.reward_scale, float | int):
            raise ValueError("training.reward_scale: resolve 'auto' first (TrainingConfig.resolved)")
        self.config = config
        self.actors = list(actors)
        self.critic = critic
        self.actor_optimizers = [torch.optim.Adam(a.parameters(), lr=config.lr_actor) for a in self.actors]
        self.critic_optimizer = torch.optim.Adam(critic.parameters(), lr=config.lr_critic)
        self.target_critic = copy.deepcopy(critic) if config.target_network else None
        if self.target_critic is not None:
            self.target_critic.requires_grad_(False)
        self.updates = 0  # update rounds done
        self._batched: BatchedLearner | None = None

    @property
    def n_agents(self) -> int:
        return len(self.actors)

    @property
    def batches_per_update(self) -> int:
        """Mini-batches one :meth:`update` consumes: M (per_agent, Alg. 1 line 14 in the UAV loop) or 1."""
        return self.n_agents if self.config.update_scheme == "per_agent" else 1

    @property
    def batched(self) -> BatchedLearner:
        """This run as a batch of one: the update code shared with batched offline training."""
        if self._batched is None:
            self._batched = BatchedLearner([self])
        return self._batched

    def td_error(self, batch: Batch) -> torch.Tensor:
        """delta = c r + gamma V(s') - V(s)  (Eq. delta) for a mini-batch (n, ...): see BatchedLearner."""
        return self.batched.td_error(batch.with_run_axis())[0]

    def update(self, batches: Batch | Sequence[Batch]) -> dict[str, float]:
        """One round of Algorithm 1 lines 13-17 (BatchedLearner.update with one run); mean losses.

        per_agent: for each UAV m its own mini-batch, a critic step, an actor-m step; joint: one
        mini-batch, one critic step, every actor steps. A single Batch given to per_agent is reused.
        """
        if isinstance(batches, Batch):
            batches = [batches] * self.batches_per_update
        return self.batched.update([b.with_run_axis() for b in batches])[0]

    def update_from(self, buffer: ReplayBuffer, rng: np.random.Generator | None = None) -> dict[str, float]:
        """Sample the round's mini-batch(es) from ``buffer`` and :meth:`update`."""
        n = self.config.batch_size
        return self.update([buffer.sample(n, rng) for _ in range(self.batches_per_update)])

    def actor_architecture(self, m: int) -> str:
        return self.actors[m].architecture()

    def state_dict(self) -> dict:
        """Networks and optimizer states in the checkpoint layout (docs/architecture.md)."""
        return {
            "actors": [a.state_dict() for a in self.actors],
            "critic": self.critic.state_dict(),
            "optimizers": {
                "actors": [o.state_dict() for o in self.actor_optimizers],
                "critic": self.critic_optimizer.state_dict(),
            },
            "learner": {
                "updates": self.updates,
                "target_critic": None if self.target_critic is None else self.target_critic.state_dict(),
            },
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` output (a loaded checkpoint dict works as is)."""
        if len(state["actors"]) != self.n_agents:
            raise ValueError(f"actors: checkpoint has {len(state['actors'])}, learner has {self.n_agents}")
        for actor, sd in zip(self.actors, state["actors"], strict=True):
            actor.load_state_dict(sd)
        self.critic.load_state_dict(state["critic"])
        for opt, sd in zip(self.actor_optimizers, state["optimizers"]["actors"], strict=True):
            opt.load_state_dict(sd)
        self.critic_optimizer.load_state_dict(state["optimizers"]["critic"])
        learner = state.get("learner", {})
        self.updates = int(learner.get("updates", 0))
        if self.target_critic is not None:
            target = learner.get("target_critic")
            self.target_critic.load_state_dict(target if target is not None else self.critic.state_dict())


__all__ = ["CTDELearner", "act"]
