"""Decentralized epsilon-greedy action selection (paper section 5-B "Quantum Actor", Algorithm 1 line 5).

One function chooses actions from the actors' probabilities, :func:`select_actions`; every caller goes
through it with its own RNG, so the random-number order is the same everywhere: the offline rollout
(a batch of episodes, or one per run of a batch), greedy evaluation, and the agent node (one
observation, B = 1). Per call it draws, in this order, the exploration uniforms (B, M), the sampling
uniforms (B, M) and the uniform random actions (B, M), whatever epsilon and the selection are.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

SELECTIONS = ("argmax", "sample")


def select_actions(probs: np.ndarray | None, shape: tuple[int, int], epsilon: float | np.ndarray,
                   rng: np.random.Generator, selection: str = "argmax", n_actions: int = 5) -> np.ndarray:
    """Actions (B, M) from pi (B, M, A) (``None``: the random walk), epsilon-greedy.

    ``selection`` "argmax" takes the most probable action, "sample" draws from pi. With probability
    epsilon (scalar or per row (B,)) the action is uniform.
    """
    return epsilon_greedy(probs, shape, epsilon, rng, selection, n_actions)[0]


def epsilon_greedy(probs: np.ndarray | None, shape: tuple[int, int], epsilon: float | np.ndarray,
                   rng: np.random.Generator, selection: str = "argmax",
                   n_actions: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """:func:`select_actions` and which of the actions were explored (uniform), both (B, M)."""
    if selection not in SELECTIONS:
        raise ValueError(f"selection: must be 'argmax' or 'sample', got {selection!r}")
    explore_u, sample_u, random_actions = _draws(rng, shape, n_actions)
    if probs is None:
        return random_actions, np.ones(shape, dtype=bool)
    if probs.shape[-1] != n_actions:
        raise ValueError(f"actors return {probs.shape[-1]} logits, expected n_actions={n_actions}")
    if selection == "argmax":
        chosen = probs.argmax(axis=-1)
    else:
        cdf = np.cumsum(probs, axis=-1)
        chosen = np.minimum((cdf < sample_u[..., None] * cdf[..., -1:]).sum(axis=-1), n_actions - 1)
    eps = np.asarray(epsilon, dtype=np.float64)
    eps = eps.reshape(-1, 1) if eps.ndim else eps
    explored = explore_u < eps
    return np.where(explored, random_actions, chosen).astype(np.int64, copy=False), explored


def _draws(rng: np.random.Generator, shape: tuple[int, int],
           n_actions: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exploration uniforms, the sampling uniforms and the random actions, in this order."""
    if shape == (1, 1):  # one choice (the agent's): scalar draws are the same stream (tested), 5x cheaper
        explore, sample, action = rng.random(), rng.random(), rng.integers(0, n_actions)
        return np.array([[explore]]), np.array([[sample]]), np.array([[action]], dtype=np.int64)
    return rng.random(shape), rng.random(shape), rng.integers(0, n_actions, size=shape, dtype=np.int64)


def action_probabilities(actors: Sequence[nn.Module], observations: torch.Tensor) -> np.ndarray:
    """pi_theta_m(.|o_m) (B, M, A) float64: actor m sees only o_m = observations[:, m]."""
    if len(actors) != observations.shape[1]:
        raise ValueError(f"observations has {observations.shape[1]} agents, there are {len(actors)} actors")
    with torch.no_grad():
        return np.stack([torch.softmax(actors[m](observations[:, m]), dim=-1).double().numpy()
                         for m in range(len(actors))], axis=1)


def act(actors: Sequence[nn.Module] | None, observations: np.ndarray | torch.Tensor,
        epsilon: float | np.ndarray, rng: np.random.Generator, selection: str = "argmax",
        n_actions: int = 5) -> np.ndarray:
    """Decentralized epsilon-greedy actions (B, M) of the fleet ``actors`` (``None``: random walk)."""
    obs = torch.as_tensor(np.asarray(observations), dtype=torch.float32)
    if obs.ndim != 3:
        raise ValueError(f"observations: expected shape (B, M, obs_dim), got {tuple(obs.shape)}")
    if selection not in SELECTIONS:
        raise ValueError(f"selection: must be 'argmax' or 'sample', got {selection!r}")
    probs = None if actors is None else action_probabilities(actors, obs)
    return select_actions(probs, tuple(obs.shape[:2]), epsilon, rng, selection, n_actions)


__all__ = ["SELECTIONS", "act", "action_probabilities", "epsilon_greedy", "select_actions"]
