"""Lockstep bookkeeping of the simulator: one open step, the moves received for it, the move timeout.

The sim opens a step when it publishes the observations of ``(episode, step)``, offers every
received move to :meth:`Lockstep.offer`, and closes the step as soon as every live UAV answered
(:attr:`Lockstep.complete`) or the move timeout expired (:meth:`Lockstep.expired`). Closing
returns the joint action; a live UAV whose move did not arrive in time plays hover
(action 0) and is counted as a timeout, so the fleet never stalls on a dead or slow agent.
A move made with parameters older than :attr:`Lockstep.min_version` is dropped too (the UAV hovers):
the sim sets it to the version an episode's synchronisation point established.
Time is passed in explicitly (seconds, any monotonic clock), which keeps this class pure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

HOVER = 0  # qmacn_msgs/Move.HOVER, action index 0

# Reasons a move is rejected (also the keys of the sim's drop counter).
UNKNOWN_UAV = "unknown_uav"
ACTION_OUT_OF_RANGE = "action_out_of_range"
STALE_STEP = "stale_step"
FUTURE_STEP = "future_step"
DUPLICATE = "duplicate_move"
DEAD_UAV = "dead_uav"
NO_STEP_OPEN = "no_step_open"
OLD_PARAMETERS = "old_parameters"  # made with a version older than min_version


@dataclass(frozen=True)
class ClosedStep:
    """The outcome of one lockstep step."""

    episode: int
    step: int
    actions: np.ndarray  # (M,) int64, hover for missing moves and dead UAVs
    timed_out: tuple[int, ...]  # live UAVs whose move did not arrive in time
    policy_versions: tuple[int, ...]  # per UAV, the version its move used (-1 when none arrived)
    latency_s: float  # from opening the step to closing it


class Lockstep:
    """Collects the moves of the live UAVs for the open ``(episode, step)``."""

    def __init__(self, n_uavs: int, n_actions: int, timeout_s: float) -> None:
        if n_uavs < 1 or n_actions < 1:
            raise ValueError("n_uavs and n_actions must be >= 1")
        if not timeout_s > 0:
            raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
        self.n_uavs = n_uavs
        self.n_actions = n_actions
        self.timeout_s = float(timeout_s)
        self.total_timeouts = 0
        self.min_version = 0  # a move of an older parameter version is dropped (OLD_PARAMETERS)
        self.timeouts_per_uav = np.zeros(n_uavs, dtype=np.int64)
        self.consecutive_timeouts = np.zeros(n_uavs, dtype=np.int64)  # since each UAV's last move taken
        self._key: tuple[int, int] | None = None
        self._opened_at = 0.0
        self._expected = np.zeros(n_uavs, dtype=bool)
        self._actions = np.full(n_uavs, HOVER, dtype=np.int64)
        self._received = np.zeros(n_uavs, dtype=bool)
        self._versions = np.full(n_uavs, -1, dtype=np.int64)

    @property
    def is_open(self) -> bool:
        return self._key is not None

    @property
    def key(self) -> tuple[int, int] | None:
        """The open ``(episode, step)``, or None between steps."""
        return self._key

    def open(self, episode: int, step: int, alive: Sequence[bool], now: float) -> None:
        """Start waiting for the moves of ``(episode, step)`` from the UAVs with ``alive[m]``."""
        if self._key is not None:
            raise RuntimeError(f"step {self._key} is still open")
        alive = np.asarray(alive, dtype=bool)
        if alive.shape != (self.n_uavs,):
            raise ValueError(f"alive must have shape ({self.n_uavs},), got {alive.shape}")
        self._key = (int(episode), int(step))
        self._opened_at = float(now)
        self._expected = alive.copy()
        self._actions.fill(HOVER)
        self._received.fill(False)
        self._versions.fill(-1)

    def offer(self, uav_id: int, episode: int, step: int, action: int, policy_version: int) -> str | None:
        """Take one move; returns None if accepted, else the reason it was dropped (:meth:`check`)."""
        reason = self.check(uav_id, episode, step, action, policy_version)
        if reason is None:
            self._received[uav_id] = True
            self._actions[uav_id] = action
            self._versions[uav_id] = policy_version
        return reason

    def check(self, uav_id: int, episode: int, step: int, action: int, policy_version: int) -> str | None:
        """Why :meth:`offer` would drop this move now (None: it would take it), changing nothing.

        It reads nothing but these numbers, so it holds whoever sent the move: the sim drops a move it
        refuses before authenticating it (docs/fleet.md "Bounded cost per message")."""
        if not 0 <= uav_id < self.n_uavs:
            return UNKNOWN_UAV
        if not 0 <= action < self.n_actions:
            return ACTION_OUT_OF_RANGE
        if self._key is None:
            return NO_STEP_OPEN
        key = (int(episode), int(step))
        if key < self._key:
            return STALE_STEP
        if key > self._key:
            return FUTURE_STEP
        if not self._expected[uav_id]:
            return DEAD_UAV
        if self._received[uav_id]:
            return DUPLICATE
        if policy_version < self.min_version:
            return OLD_PARAMETERS
        return None

    @property
    def complete(self) -> bool:
        """True when every live UAV of the open step has answered."""
        return self._key is not None and bool(np.all(self._received | ~self._expected))

    def expired(self, now: float) -> bool:
        """True when the open step has waited longer than the move timeout."""
        return self._key is not None and now - self._opened_at >= self.timeout_s

    def open_for(self, now: float) -> float:
        """How long the open step has waited for its moves (s; 0 between steps)."""
        return float(now) - self._opened_at if self._key is not None else 0.0

    def missing(self) -> tuple[int, ...]:
        """Live UAVs that have not answered the open step yet."""
        return tuple(int(m) for m in np.flatnonzero(self._expected & ~self._received))

    def close(self, now: float) -> ClosedStep:
        """End the open step: missing moves of live UAVs become hover and count as timeouts."""
        if self._key is None:
            raise RuntimeError("no step is open")
        timed_out = self.missing()
        self.consecutive_timeouts[self._received] = 0
        for m in timed_out:
            self.timeouts_per_uav[m] += 1
            self.consecutive_timeouts[m] += 1
        self.total_timeouts += len(timed_out)
        closed = ClosedStep(
            episode=self._key[0],
            step=self._key[1],
            actions=self._actions.copy(),
            timed_out=timed_out,
            policy_versions=tuple(int(v) for v in self._versions),
            latency_s=float(now) - self._opened_at,
        )
        self._key = None
        return closed
