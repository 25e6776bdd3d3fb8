"""The CTDE update of R independent runs as one batch (paper section 5-B, Algorithm 1 lines 13-17).

``BatchedLearner(learners)`` takes R :class:`~qmacn_ros.learning.ctde.CTDELearner` (one per run:
its actors, critic, Adam optimizers, target critic and update count) and updates all of them in one
pass: the R critics (and, per UAV m, the R actors m) are evaluated as one network stack, the R
losses are summed into one backward pass (run r's parameters get exactly the gradient of run r's
loss), and each run's own optimizers step. A run in a batch is therefore the same run as alone, up
to the rounding of batched vs single matrix products. ``CTDELearner.update`` is this code with R = 1.

Quantum actors whose stack is simulated in one call (noise-free, exact, autograd: ``QuantumStack.batched``)
are updated together after the round's critic steps: the M x R actors as one stack, one kernel call
forward and one backward instead of M (each actor's loss is its own; it reads only its own delta, which
the critic steps after it do not change). Each actor's arithmetic is the same as in the per-agent
order, bit for bit (test/test_learning_fused_actors.py); other actors (MLPs, shots, noise, parameter
shift) step one UAV at a time in Algorithm 1's order, which keeps the order of their random draws.

Mini-batches carry a leading run axis: :class:`Batch` fields (R, n, ...).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
import torch
from torch import nn

from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.replay import Batch
from qmacn_ros.learning.stacked import network_stack
from qmacn_ros.quantum.stacked import QuantumStack


class RunLearner(Protocol):
    """What a batch needs of one run's learner (:class:`~qmacn_ros.learning.ctde.CTDELearner` is one)."""

    config: TrainingConfig
    actors: list[nn.Module]
    critic: nn.Module
    target_critic: nn.Module | None
    actor_optimizers: list[torch.optim.Optimizer]
    critic_optimizer: torch.optim.Optimizer
    updates: int

    @property
    def n_agents(self) -> int: ...

    @property
    def batches_per_update(self) -> int: ...


def _same_config(learners: Sequence[RunLearner]) -> None:
    """Runs of one batch may differ in their actor learning rate only."""
    import dataclasses

    first = learners[0].config
    for other in learners[1:]:
        if dataclasses.replace(other.config, lr_actor=first.lr_actor) != first:
            raise ValueError("runs of a batch must share the training config (up to lr_actor)")
        if other.n_agents != learners[0].n_agents:
            raise ValueError("runs of a batch must have the same number of actors")


class BatchedLearner:
    """R runs' CTDE updates as one batch (see the module docstring)."""

    def __init__(self, learners: Sequence[RunLearner], fuse_actors: bool = True) -> None:
        if not learners:
            raise ValueError("BatchedLearner needs at least one run")
        _same_config(learners)
        self.learners = list(learners)
        self.config = learners[0].config
        self.n_agents = learners[0].n_agents
        self.critics = network_stack([lr.critic for lr in learners])
        self.targets = (network_stack([lr.target_critic for lr in learners])
                        if self.config.target_network else None)
        self.actors = [network_stack([lr.actors[m] for lr in learners]) for m in range(self.n_agents)]
        #: every run's every actor, UAV-major (index m R + r), where they can step as one stack
        self.all_actors = (network_stack([lr.actors[m] for m in range(self.n_agents) for lr in learners])
                           if fuse_actors else None)

    @property
    def runs(self) -> int:
        return len(self.learners)

    @property
    def batches_per_update(self) -> int:
        """Mini-batches one :meth:`update` consumes: that of every run (CTDELearner.batches_per_update)."""
        return self.learners[0].batches_per_update

    def td_error(self, batch: Batch) -> torch.Tensor:
        """delta (R, n) = c r + gamma V(s') - V(s)  (Eq. delta), c = training.reward_scale.

        V(s') is a constant (semi-gradient TD), from the target critics when configured; no
        bootstrap where ``terminal``. With c != 1 the critic learns the value of c r, so that its
        range beta_c can hold the return (docs/training.md "Critic range").
        """
        value = self.critics(batch.state)
        with torch.no_grad():
            bootstrap = self.targets if self.targets is not None else self.critics
            next_value = bootstrap(batch.next_state)
            not_terminal = (~batch.terminal).to(value.dtype)
        reward = self.config.reward_scale * batch.reward
        return reward + self.config.gamma * not_terminal * next_value - value

    def _reduce(self, x: torch.Tensor) -> torch.Tensor:
        """Per-run reduction over the mini-batch: (R, n) -> (R,)."""
        return x.sum(dim=-1) if self.config.critic_loss_reduction == "sum" else x.mean(dim=-1)

    def _step(self, optimizers: Sequence[torch.optim.Optimizer], modules: Sequence[nn.Module],
              losses: torch.Tensor) -> None:
        """Zero, one backward of the summed run losses, clip per network, step every run's optimizer."""
        for opt in optimizers:
            opt.zero_grad(set_to_none=True)
        losses.sum().backward()
        for opt, module in zip(optimizers, modules, strict=True):
            if self.config.grad_clip_norm > 0:
                nn.utils.clip_grad_norm_(module.parameters(), self.config.grad_clip_norm)
            opt.step()

    def _log_prob(self, m: int, observations: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        logits = self.actors[m](observations[:, :, m])  # (R, n, A): actor m sees o_m only
        return torch.log_softmax(logits, dim=-1).gather(2, actions[:, :, m:m + 1]).squeeze(2)

    def _fused_actor_step(self, pending: Sequence[tuple[Batch, int, torch.Tensor]]) -> list[np.ndarray]:
        """Eq. (l_actor) for every (batch, m, delta) of the round, all M x R actors as one stack and one
        backward; each run's actor-m loss (R,) per m, in UAV order."""
        assert self.all_actors is not None and [m for _, m, _ in pending] == list(range(self.n_agents))
        observations = torch.cat([batch.observations[:, :, m] for batch, m, _ in pending])  # (M R, n, obs)
        actions = torch.cat([batch.actions[:, :, m] for batch, m, _ in pending])  # (M R, n)
        advantage = torch.cat([delta for _, _, delta in pending])
        logits = self.all_actors(observations)
        log_prob = torch.log_softmax(logits, dim=-1).gather(2, actions.unsqueeze(2)).squeeze(2)
        actor_loss = -self._reduce(advantage * log_prob)  # (M R,)
        self._step([lr.actor_optimizers[m] for m in range(self.n_agents) for lr in self.learners],
                   [lr.actors[m] for m in range(self.n_agents) for lr in self.learners], actor_loss)
        return list(actor_loss.detach().double().numpy().reshape(self.n_agents, self.runs))

    def update(self, batches: Batch | Sequence[Batch]) -> list[dict[str, float]]:
        """One round of Algorithm 1 lines 13-17 for every run; returns each run's mean losses.

        per_agent: for each UAV m, with its own mini-batch: critic step on L = reduce(delta^2)
        (Eq. l_critic), then actor m step on -reduce(delta * log pi_m(a_m|o_m)) (Eq. l_actor, gradient
        ascent), delta from the critic before its step and held constant for the actor.
        joint: one mini-batch, one critic step, every actor steps on the same delta.
        A single Batch given to per_agent is reused for every UAV.
        """
        if isinstance(batches, Batch):
            batches = [batches] * self.batches_per_update
        if len(batches) != self.batches_per_update:
            raise ValueError(f"update needs {self.batches_per_update} batches, got {len(batches)}")
        critic_losses, actor_losses, abs_td = [], [], []
        everyone = list(range(self.n_agents))
        agent_groups = [[m] for m in everyone] if len(batches) > 1 else [everyone]
        critic_opts = [lr.critic_optimizer for lr in self.learners]
        critics = [lr.critic for lr in self.learners]
        fused = isinstance(self.all_actors, QuantumStack) and self.all_actors.batched
        pending: list[tuple[Batch, int, torch.Tensor]] = []  # (batch, m, delta) of the fused actor step
        for batch, agents in zip(batches, agent_groups, strict=True):
            delta = self.td_error(batch)
            critic_loss = self._reduce(delta.pow(2))  # Eq. (l_critic), per run
            self._step(critic_opts, critics, critic_loss)
            advantage = delta.detach()
            for m in agents:
                if fused:
                    pending.append((batch, m, advantage))
                    continue
                actor_loss = -self._reduce(advantage * self._log_prob(m, batch.observations, batch.actions))
                self._step([lr.actor_optimizers[m] for lr in self.learners],
                           [lr.actors[m] for lr in self.learners], actor_loss)  # Eq. (l_actor)
                actor_losses.append(actor_loss.detach().double().numpy())
            critic_losses.append(critic_loss.detach().double().numpy())
            abs_td.append(advantage.abs().mean(dim=-1).double().numpy())
        if pending:
            actor_losses = self._fused_actor_step(pending)
        for learner in self.learners:
            learner.updates += 1
            if learner.target_critic is not None and learner.updates % self.config.target_update_period == 0:
                learner.target_critic.load_state_dict(learner.critic.state_dict())
        c, a, t = (np.mean(np.stack(v), axis=0) for v in (critic_losses, actor_losses, abs_td))
        return [{"critic_loss": float(c[r]), "actor_loss": float(a[r]), "abs_td_error": float(t[r])}
                for r in range(self.runs)]


__all__ = ["BatchedLearner", "RunLearner"]
