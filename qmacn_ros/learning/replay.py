"""Replay buffer D of Algorithm 1 (lines 9-10 Enqueue, line 14 mini-batch sampling).

A transition is xi = {s^t, o^t, a^t, r^t, s^{t+1}, o^{t+1}} plus a ``terminal`` flag (no bootstrap
from s^{t+1}). States and observations are stored as given: the network inputs (normalised, float32).
First in, first out once ``capacity`` is reached. A buffer whose full size exceeds the memory available
(or ``memory_limit_bytes``) is refused when it is made (:mod:`qmacn_ros.learning.replay_memory`).

:class:`RunReplay` holds the buffers of R independent runs as one array with a run axis (each run
with its own fill level and its own sampling RNG); :class:`ReplayBuffer` is one run of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
import torch

from qmacn_ros.learning.replay_memory import check_buffer_fits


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

    def with_run_axis(self) -> Batch:
        """The same mini-batch with a leading run axis of length 1 (BatchedLearner's layout)."""
        return Batch(**{f.name: getattr(self, f.name).unsqueeze(0) for f in fields(self)})


class RunReplay:
    """R fixed-capacity FIFO replay buffers in one array (run axis first), uniform sampling per run."""

    FIELDS = ("state", "observations", "actions", "reward", "next_state", "next_observations", "terminal")

    def __init__(self, runs: int, capacity: int, state_dim: int, n_uavs: int, obs_dim: int,
                 seeds: Sequence[int] = (), n_actions: int = 5,
                 memory_limit_bytes: int | None = None) -> None:
        if runs < 1:
            raise ValueError(f"runs: must be >= 1, got {runs}")
        if capacity < 1:
            raise ValueError(f"capacity: must be >= 1, got {capacity}")
        seeds = list(seeds) or [0] * runs
        if len(seeds) != runs:
            raise ValueError(f"seeds: expected {runs}, got {len(seeds)}")
        self.runs, self.capacity = int(runs), int(capacity)
        self.state_dim, self.n_uavs, self.obs_dim, self.n_actions = state_dim, n_uavs, obs_dim, n_actions
        # the arrays take their pages only as they fill: refuse at once what could never fill
        self.nbytes = check_buffer_fits(capacity, state_dim, n_uavs, obs_dim, runs, memory_limit_bytes)
        r, c = self.runs, self.capacity
        self.data = {
            "state": np.zeros((r, c, state_dim), np.float32),
            "observations": np.zeros((r, c, n_uavs, obs_dim), np.float32),
            "actions": np.zeros((r, c, n_uavs), np.int64),
            "reward": np.zeros((r, c), np.float32),
            "next_state": np.zeros((r, c, state_dim), np.float32),
            "next_observations": np.zeros((r, c, n_uavs, obs_dim), np.float32),
            "terminal": np.zeros((r, c), np.bool_),
        }
        self.pos = np.zeros(r, np.int64)
        self.size = np.zeros(r, np.int64)
        self.rngs = [np.random.default_rng(s) for s in seeds]

    def add(self, active: np.ndarray, runs: Sequence[int] | None = None, **values: np.ndarray) -> None:
        """Enqueue, for every run ``runs[i]`` (default: all), the rows b of ``values[field][i, b]``
        where ``active[i, b]``.

        ``values`` has every field of :attr:`FIELDS` with shape (R', B, ...). Raises ValueError naming
        the field on a wrong shape, a non-finite value or an invalid action.
        """
        runs = np.arange(self.runs) if runs is None else np.asarray(runs, dtype=np.int64)
        active = np.asarray(active, dtype=bool)
        if active.ndim != 2 or active.shape[0] != len(runs):
            raise ValueError(f"active: expected shape ({len(runs)}, B), got {active.shape}")
        if set(values) != set(self.FIELDS):
            raise ValueError(f"add needs the fields {self.FIELDS}, got {sorted(values)}")
        rows = {}
        for name in self.FIELDS:
            target, arr = self.data[name], np.asarray(values[name])
            if arr.shape[:2] != active.shape or arr.shape[2:] != target.shape[2:]:
                raise ValueError(f"{name}: expected shape {active.shape + target.shape[2:]}, got {arr.shape}")
            arr = arr[active]
            if name == "actions":
                if (not np.issubdtype(arr.dtype, np.integer) or arr.min(initial=0) < 0
                        or arr.max(initial=0) >= self.n_actions):
                    raise ValueError(f"actions: must be integers in [0, {self.n_actions}), got {arr!r}")
            elif name != "terminal" and not np.all(np.isfinite(arr)):
                raise ValueError(f"{name}: contains NaN or infinite values")
            rows[name] = arr.astype(target.dtype, copy=False)
        counts = active.sum(axis=1)
        rank = np.cumsum(active, axis=1)  # 1-based order of each active row within its run
        keep = active & (rank > (counts - self.capacity)[:, None])  # more than capacity: keep the tail
        run_of = np.broadcast_to(runs[:, None], active.shape)[keep]
        slot = ((self.pos[runs][:, None] + rank - 1) % self.capacity)[keep]
        kept = keep[active]
        for name, arr in rows.items():
            self.data[name][run_of, slot] = arr[kept]
        self.pos[runs] = (self.pos[runs] + counts) % self.capacity
        self.size[runs] = np.minimum(self.capacity, self.size[runs] + counts)

    def sample(self, n: int, rngs: Sequence[np.random.Generator] | None = None,
               runs: Sequence[int] | None = None) -> Batch:
        """``n`` transitions per run drawn uniformly with replacement: a Batch with fields (R', n, ...)
        for the runs ``runs`` (default all), run ``runs[i]`` drawing from ``rngs[i]`` (default: the
        run's own RNG)."""
        runs = list(range(self.runs)) if runs is None else list(runs)
        sizes = self.size[runs]
        if np.any(sizes == 0):
            raise ValueError("cannot sample from an empty replay buffer")
        rngs = [self.rngs[r] for r in runs] if rngs is None else rngs
        idx = np.stack([rng.integers(0, size, size=n) for rng, size in zip(rngs, sizes, strict=True)])
        rows = np.asarray(runs)[:, None]
        return Batch(**{k: torch.from_numpy(v[rows, idx]) for k, v in self.data.items()})

    def run_state_dict(self, r: int) -> dict:
        """Run r's contents (filled part), write position and sampling RNG state (ReplayBuffer layout)."""
        size = int(self.size[r])
        return {
            "capacity": self.capacity,
            "pos": int(self.pos[r]),
            "size": size,
            "data": {k: torch.from_numpy(v[r, :size].copy()) for k, v in self.data.items()},
            "rng": self.rngs[r].bit_generator.state,
        }

    def load_run_state_dict(self, r: int, state: dict) -> None:
        """Restore what :meth:`run_state_dict` (or ReplayBuffer.state_dict) returned into run r."""
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"capacity: checkpoint has {state['capacity']}, buffer has {self.capacity}")
        size = int(state["size"])
        for k, target in self.data.items():
            value = state["data"][k].numpy()
            if value.shape != (size, *target.shape[2:]):
                raise ValueError(f"{k}: checkpoint shape {value.shape} does not match the buffer")
            target[r, :size] = value
        self.size[r], self.pos[r] = size, int(state["pos"])
        self.rngs[r].bit_generator.state = state["rng"]


class ReplayBuffer:
    """One run's fixed-capacity FIFO of transitions with uniform sampling (a RunReplay of one run)."""

    def __init__(self, capacity: int, state_dim: int, n_uavs: int, obs_dim: int, seed: int = 0,
                 n_actions: int = 5) -> None:
        self._runs = RunReplay(1, capacity, state_dim, n_uavs, obs_dim, [seed], n_actions)
        self.capacity = self._runs.capacity
        self.state_dim, self.n_uavs, self.obs_dim, self.n_actions = state_dim, n_uavs, obs_dim, n_actions

    def __len__(self) -> int:
        return int(self._runs.size[0])

    def add(self, state: np.ndarray, observations: np.ndarray, actions: np.ndarray, reward: np.ndarray,
            next_state: np.ndarray, next_observations: np.ndarray, terminal: np.ndarray) -> None:
        """Enqueue one transition, or a batch of them along a leading dimension.

        Raises ValueError naming the field on a wrong shape, a non-finite value or an invalid action.
        """
        values = dict(zip(RunReplay.FIELDS, (state, observations, actions, reward, next_state,
                                             next_observations, terminal), strict=True))
        single = np.ndim(reward) == 0
        n = 1 if single else len(np.asarray(reward))
        arrays = {}
        for name, value in values.items():
            arr = np.asarray(value)
            arr = arr[None] if single else arr
            expected = self._runs.data[name].shape[2:]
            if arr.shape[1:] != expected:
                raise ValueError(f"{name}: expected trailing shape {expected}, got {np.shape(value)}")
            if len(arr) != n:
                raise ValueError("all fields must have the same leading (batch) length")
            arrays[name] = arr[None]
        self._runs.add(np.ones((1, n), dtype=bool), **arrays)

    def sample(self, n: int, rng: np.random.Generator | None = None) -> Batch:
        """``n`` transitions drawn uniformly with replacement (from ``rng`` or the buffer's own)."""
        batch = self._runs.sample(n, None if rng is None else [rng])
        return Batch(**{f.name: getattr(batch, f.name)[0] for f in fields(batch)})

    def state_dict(self) -> dict:
        """Contents (filled part only) as tensors, the write position and the sampling RNG state."""
        return self._runs.run_state_dict(0)

    def load_state_dict(self, state: dict) -> None:
        """Restore what :meth:`state_dict` returned (same capacity and dimensions)."""
        self._runs.load_run_state_dict(0, state)
