"""Simulated time: the one mapping from a fleet's (episode, step) to simulated seconds (no rclpy).

The sim publishes it on ``/clock`` and stamps every message it publishes with it; the nodes started with
``use_sim_time`` follow it (docs/fleet.md "Simulated time"). Episode ``e`` owns ``T + 1`` slots of
``step_s`` seconds, ``T`` being the profile's steps per episode (``env.world.episode_s / step_s``): its
states ``k = 0..T`` (``k`` moves made) are at

    t(e, k) = (e (T + 1) + k + 1) step_s

The first slot (``t = 0``) is before the run: time zero means "no time yet" to ROS clients (rclpy's
TimeSource before the first ``/clock``, tf2's "latest"), so no state is stamped with it. An episode's last
state is one ``step_s`` before the next episode's first, whether it ended at
``k = T``, earlier (every battery empty, the sim's ``max_steps_per_episode``) or later episodes were cut:
the mapping depends on ``(e, k)`` only, never on how earlier episodes ended, and it increases strictly
along a run. It is computed in integer nanoseconds (no rounding drift over long runs).
"""

from __future__ import annotations

from dataclasses import dataclass

from qmacn_ros.env.config import EnvConfig

NS_PER_S = 1_000_000_000

__all__ = ["NS_PER_S", "SimTime"]


@dataclass(frozen=True)
class SimTime:
    """``t(e, k) = (e (T + 1) + k + 1) step_s``, ``T = steps_per_episode``, ``step_s = step_ns / 1e9``."""

    steps_per_episode: int
    step_ns: int

    def __post_init__(self) -> None:
        if self.steps_per_episode < 1 or self.step_ns < 1:
            raise ValueError(f"steps_per_episode and step_ns must be >= 1, got {self.steps_per_episode}, "
                             f"{self.step_ns}")

    @classmethod
    def of(cls, config: EnvConfig) -> SimTime:
        """The mapping of an env section: its steps per episode and ``world.step_s``."""
        return cls(config.steps_per_episode, round(config.world.step_s * NS_PER_S))

    def ns(self, episode: int, step: int) -> int:
        """Simulated nanoseconds of state ``step`` (moves made, ``0..T``) of ``episode`` (``>= 0``)."""
        if episode < 0 or not 0 <= step <= self.steps_per_episode:
            raise ValueError(f"(episode, step) = ({episode}, {step}): need episode >= 0 and "
                             f"0 <= step <= {self.steps_per_episode}")
        return (int(episode) * (self.steps_per_episode + 1) + int(step) + 1) * self.step_ns

    def seconds(self, episode: int, step: int) -> float:
        """:meth:`ns` in seconds."""
        return self.ns(episode, step) / NS_PER_S

    def stamp(self, episode: int, step: int) -> tuple[int, int]:
        """:meth:`ns` as a ``builtin_interfaces/Time``'s ``(sec, nanosec)``."""
        return divmod(self.ns(episode, step), NS_PER_S)

    def episode_step(self, ns: int) -> tuple[int, int]:
        """The ``(episode, step)`` whose time is ``ns``; ValueError if ``ns`` is no state's time."""
        slot, rest = divmod(int(ns), self.step_ns)
        if rest or slot < 1:
            raise ValueError(f"{ns} ns is not a positive multiple of the step ({self.step_ns} ns)")
        episode, step = divmod(slot - 1, self.steps_per_episode + 1)
        return int(episode), int(step)
