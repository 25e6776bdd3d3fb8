"""Replay buffer D of Algorithm 1 (lines 9-10 Enqueue, line 14 mini-batch sampling).

A transition is xi = {s^t, o^t, a^t, r^t, s^{t+1}, o^{t+1}} plus a ``terminal`` flag (no bootstrap
from s^{t+1}). States and observations are stored as given: the network inputs (normalised, float32).
First in, first out once ``capacity`` is reached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class Batch:
    """A mini-batch of transitions as torch tensors (leading dim = batch)."""

    state: torch.Tensor  # (B, state_dim) float32
    observations: torch.Tensor  # (B, M, obs_dim) float32
    actions: torch.Tensor  # (B, M) int64
    reward: torch.Tensor  # (B,) float32
    next_state: torch.Tensor  # (B, state_dim) float32
    next_observations: torch.Tensor  # (B, M, obs_dim) float32
    terminal: torch.Tensor  # (B,) bool: True = do not bootstrap from next_state


class ReplayBuffer:
    """Fixed-capacity FIFO of transitions with uniform sampling."""

    _FIELDS = ("state", "observations", "actions", "reward", "next_state", "next_observations", "terminal")

    def __init__(self, capacity: int, state_dim: int, n_uavs: int, obs_dim: int, seed: int = 0,
                 n_actions: int = 5) -> None:
        if capacity < 1:
            raise ValueError(f"capacity: must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.state_dim, self.n_uavs, self.obs_dim, self.n_actions = state_dim, n_uavs, obs_dim, n_actions
        self._data = {
            "state": np.zeros((capacity, state_dim), np.float32),
            "observations": np.zeros((capacity, n_uavs, obs_dim), np.float32),
            "actions": np.zeros((capacity, n_uavs), np.int64),
            "reward": np.zeros((capacity,), np.float32),
            "next_state": np.zeros((capacity, state_dim), np.float32),
            "next_observations": np.zeros((capacity, n_uavs, obs_dim), np.float32),
            "terminal": np.zeros((capacity,), np.bool_),
        }
        self._pos = 0
        self._size = 0
        self._rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return self._size

    def add(self, state: np.ndarray, observations: np.ndarray, actions: np.ndarray, reward: np.ndarray,
            next_state: np.ndarray, next_observations: np.ndarray, terminal: np.ndarray) -> None:
        """Enqueue one transition, or a batch of them along a leading dimension.

        Raises ValueError naming the field on a wrong shape, a non-finite value or an invalid action.
        """
        values = dict(zip(self._FIELDS, (state, observations, actions, reward, next_state,
                                         next_observations, terminal), strict=True))
        single = np.ndim(reward) == 0
        arrays = {}
        for name, value in values.items():
            target = self._data[name]
            arr = np.asarray(value)
            if single:
                arr = arr[None]
            if arr.shape[1:] != target.shape[1:]:
                raise ValueError(f"{name}: expected trailing shape {target.shape[1:]}, got {np.shape(value)}")
            if name in ("actions", "terminal"):
                if name == "actions" and (not np.issubdtype(arr.dtype, np.integer)
                                          or arr.min(initial=0) < 0 or arr.max(initial=0) >= self.n_actions):
                    raise ValueError(f"actions: must be integers in [0, {self.n_actions}), got {arr!r}")
            elif not np.all(np.isfinite(arr)):
                raise ValueError(f"{name}: contains NaN or infinite values")
            arrays[name] = arr.astype(target.dtype, copy=False)
        n = len(arrays["reward"])
        if any(len(a) != n for a in arrays.values()):
            raise ValueError("all fields must have the same leading (batch) length")
        for start in range(0, n, self.capacity):  # a batch larger than capacity keeps its tail
            chunk = {k: v[start:start + self.capacity] for k, v in arrays.items()}
            m = len(chunk["reward"])
            idx = (self._pos + np.arange(m)) % self.capacity
            for k, v in chunk.items():
                self._data[k][idx] = v
            self._pos = int((self._pos + m) % self.capacity)
            self._size = int(min(self.capacity, self._size + m))

    def sample(self, n: int, rng: np.random.Generator | None = None) -> Batch:
        """``n`` transitions drawn uniformly with replacement (from ``rng`` or the buffer's own)."""
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = (rng or self._rng).integers(0, self._size, size=n)
        return Batch(**{k: torch.from_numpy(v[idx]) for k, v in self._data.items()})

    def state_dict(self) -> dict:
        """Contents (filled part only) as tensors, the write position and the sampling RNG state."""
        order = np.arange(self._size)
        return {
            "capacity": self.capacity,
            "pos": self._pos,
            "size": self._size,
            "data": {k: torch.from_numpy(v[order].copy()) for k, v in self._data.items()},
            "rng": self._rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore what :meth:`state_dict` returned (same capacity and dimensions)."""
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"capacity: checkpoint has {state['capacity']}, buffer has {self.capacity}")
        size = int(state["size"])
        for k, target in self._data.items():
            value = state["data"][k].numpy()
            if value.shape != (size, *target.shape[1:]):
                raise ValueError(f"{k}: checkpoint shape {value.shape} does not match the buffer")
            target[:size] = value
        self._size, self._pos = size, int(state["pos"])
        self._rng.bit_generator.state = state["rng"]
