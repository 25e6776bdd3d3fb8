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

from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.replay import Batch, ReplayBuffer


class CTDELearner:
    """M actors pi_theta_m(a|o_m), one centralized critic V_phi(s), their Adam optimizers."""

    def __init__(self, actors: Sequence[nn.Module], critic: nn.Module, config: TrainingConfig) -> None:
        if len(actors) < 1:
            raise ValueError("CTDELearner needs at least one actor")
        self.config = config
        self.actors = list(actors)
        self.critic = critic
        self.actor_optimizers = [torch.optim.Adam(a.parameters(), lr=config.lr_actor) for a in self.actors]
        self.critic_optimizer = torch.optim.Adam(critic.parameters(), lr=config.lr_critic)
        self.target_critic = copy.deepcopy(critic) if config.target_network else None
        if self.target_critic is not None:
            self.target_critic.requires_grad_(False)
        self.updates = 0  # update rounds done

    @property
    def n_agents(self) -> int:
        return len(self.actors)

    @property
    def batches_per_update(self) -> int:
        """Mini-batches one :meth:`update` consumes: M (per_agent, Alg. 1 line 14 in the UAV loop) or 1."""
        return self.n_agents if self.config.update_scheme == "per_agent" else 1

    def td_error(self, batch: Batch) -> torch.Tensor:
        """delta = r + gamma V(s') - V(s)  (Eq. delta); V(s') is a constant (semi-gradient TD).

        No bootstrap where ``terminal``; V(s') from the target critic when one is configured.
        """
        value = self.critic(batch.state)
        with torch.no_grad():
            bootstrap_net = self.target_critic if self.target_critic is not None else self.critic
            next_value = bootstrap_net(batch.next_state)
            not_terminal = (~batch.terminal).to(value.dtype)
        return batch.reward + self.config.gamma * not_terminal * next_value - value

    def _reduce(self, x: torch.Tensor) -> torch.Tensor:
        return x.sum() if self.config.critic_loss_reduction == "sum" else x.mean()

    def _step(self, optimizer: torch.optim.Optimizer, module: nn.Module, loss: torch.Tensor) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.config.grad_clip_norm > 0:
            nn.utils.clip_grad_norm_(module.parameters(), self.config.grad_clip_norm)
        optimizer.step()

    def _log_prob(self, m: int, observations: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        logits = self.actors[m](observations[:, m])
        return torch.log_softmax(logits, dim=-1).gather(1, actions[:, m:m + 1]).squeeze(1)

    def update(self, batches: Batch | Sequence[Batch]) -> dict[str, float]:
        """One round of Algorithm 1 lines 13-17; returns the mean losses of the round.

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
        for batch, agents in zip(batches, agent_groups, strict=True):
            delta = self.td_error(batch)
            critic_loss = self._reduce(delta.pow(2))  # Eq. (l_critic)
            self._step(self.critic_optimizer, self.critic, critic_loss)
            advantage = delta.detach()
            for m in agents:
                actor_loss = -self._reduce(advantage * self._log_prob(m, batch.observations, batch.actions))
                self._step(self.actor_optimizers[m], self.actors[m], actor_loss)  # Eq. (l_actor)
                actor_losses.append(float(actor_loss.detach()))
            critic_losses.append(float(critic_loss.detach()))
            abs_td.append(float(advantage.abs().mean()))
        self.updates += 1
        if self.target_critic is not None and self.updates % self.config.target_update_period == 0:
            self.target_critic.load_state_dict(self.critic.state_dict())
        return {
            "critic_loss": float(np.mean(critic_losses)),
            "actor_loss": float(np.mean(actor_losses)),
            "abs_td_error": float(np.mean(abs_td)),
        }

    def update_from(self, buffer: ReplayBuffer, rng: np.random.Generator | None = None) -> dict[str, float]:
        """Sample the round's mini-batch(es) from ``buffer`` and :meth:`update`."""
        n = self.config.batch_size
        return self.update([buffer.sample(n, rng) for _ in range(self.batches_per_update)])

    def actor_flat_parameters(self, m: int) -> torch.Tensor:
        """theta_m as a flat float32 vector (what the learner node ships to agent m)."""
        return self.actors[m].get_flat_parameters()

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


def act(actors: Sequence[nn.Module] | None, observations: np.ndarray | torch.Tensor,
        epsilon: float | np.ndarray, rng: np.random.Generator, selection: str = "argmax",
        n_actions: int = 5) -> np.ndarray:
    """Decentralized epsilon-greedy actions (B, M): actor m sees only o_m = observations[:, m].

    ``selection`` "argmax" takes the most probable action (paper section 5-B "Quantum Actor"),
    "sample" draws from pi_theta_m. With probability epsilon (scalar or per row (B,)) the action is
    uniform. ``actors=None`` is the random walk. The RNG draws the same numbers whatever epsilon is.
    """
    obs = torch.as_tensor(np.asarray(observations), dtype=torch.float32)
    if obs.ndim != 3:
        raise ValueError(f"observations: expected shape (B, M, obs_dim), got {tuple(obs.shape)}")
    if selection not in ("argmax", "sample"):
        raise ValueError(f"selection: must be 'argmax' or 'sample', got {selection!r}")
    b, m_count, _ = obs.shape
    explore_u = rng.random((b, m_count))
    sample_u = rng.random((b, m_count))
    random_actions = rng.integers(0, n_actions, size=(b, m_count)).astype(np.int64)
    if actors is None:
        return random_actions
    if len(actors) != m_count:
        raise ValueError(f"observations has {m_count} agents but there are {len(actors)} actors")
    with torch.no_grad():
        probs = np.stack([torch.softmax(actors[m](obs[:, m]), dim=-1).double().numpy()
                          for m in range(m_count)], axis=1)  # (B, M, A)
    if probs.shape[-1] != n_actions:
        raise ValueError(f"actors return {probs.shape[-1]} logits, expected n_actions={n_actions}")
    if selection == "argmax":
        chosen = probs.argmax(axis=-1)
    else:
        cdf = np.cumsum(probs, axis=-1)
        chosen = np.minimum((cdf < sample_u[..., None] * cdf[..., -1:]).sum(axis=-1), n_actions - 1)
    eps = np.asarray(epsilon, dtype=np.float64)
    eps = eps.reshape(-1, 1) if eps.ndim else eps
    return np.where(explore_u < eps, random_actions, chosen).astype(np.int64)
