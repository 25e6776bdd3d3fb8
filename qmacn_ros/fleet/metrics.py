"""Per-episode metrics of the fleet: the content of ``qmacn_msgs/EpisodeMetrics`` (paper section 6).

The definitions and the accumulator are :mod:`qmacn_ros.env.episode_metrics` (one environment, batch
index 0, every step the sim plays).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from qmacn_ros.env.episode_metrics import EpisodeAccumulator, uav_mean


@dataclass(frozen=True)
class EpisodeSummary:
    """Metrics of one finished episode."""

    episode: int
    mode: str
    steps: int
    total_reward: float
    mean_support_rate: float
    mean_total_qos: float
    mean_overlap: float
    energy_consumed_j: tuple[float, ...]
    final_residual_j: tuple[float, ...]
    mean_residual_j: float
    move_timeouts: int
    epsilon: float
    policy_version: int

    @staticmethod
    def of(accumulator: EpisodeAccumulator, episode: int, mode: str, epsilon: float) -> EpisodeSummary:
        """The summary of the episode ``accumulator`` holds (batch index 0)."""
        return EpisodeSummary(episode=int(episode), mode=mode, epsilon=float(epsilon), **accumulator.fields())

    def record(self) -> dict[str, Any]:
        """summary.json's entry: the fields and ``mean_final_residual_j`` (an EPISODE_COLUMNS column)."""
        return {**self.__dict__, "mean_final_residual_j": float(uav_mean(self.final_residual_j))}

    def one_line(self) -> str:
        """The per-episode log line."""
        return (
            f"episode {self.episode} [{self.mode}] steps={self.steps} reward={self.total_reward:.4f} "
            f"support={self.mean_support_rate:.3f} qos={self.mean_total_qos:.3f} "
            f"overlap={self.mean_overlap:.3f} energy={sum(self.energy_consumed_j):.0f}J "
            f"timeouts={self.move_timeouts} eps={self.epsilon:.3f} policy=v{self.policy_version}"
        )
