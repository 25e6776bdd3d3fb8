"""Per-episode metrics of the fleet (the content of ``qmacn_msgs/EpisodeMetrics``, paper section 6).

Definitions (one environment, batch index 0), over the steps ``t = 1..T`` played in the episode:

* ``total_reward``        sum_t r_t (Eq. (reward))
* ``mean_support_rate``   mean_t of the share of users served
* ``mean_total_qos``      mean_t of sum_mn c_mn q_mn
* ``mean_overlap``        mean_t of the overlap rate tau
* ``energy_consumed_j``   per UAV, sum_t of the energy used in step t
* ``final_residual_j``    per UAV, residual energy after the last step
* ``mean_residual_j``     mean over UAVs and steps of the residual energy after each step
* ``move_timeouts``       moves played as hover because they did not arrive in time
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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

    def one_line(self) -> str:
        """The per-episode log line."""
        return (
            f"episode {self.episode} [{self.mode}] steps={self.steps} reward={self.total_reward:.4f} "
            f"support={self.mean_support_rate:.3f} qos={self.mean_total_qos:.3f} "
            f"overlap={self.mean_overlap:.3f} energy={sum(self.energy_consumed_j):.0f}J "
            f"timeouts={self.move_timeouts} eps={self.epsilon:.3f} policy=v{self.policy_version}"
        )


class EpisodeAccumulator:
    """Accumulates the per-step values of one episode into an :class:`EpisodeSummary`."""

    def __init__(self, n_uavs: int) -> None:
        self.n_uavs = n_uavs
        self.reset()

    def reset(self) -> None:
        self.steps = 0
        self._reward = 0.0
        self._support = 0.0
        self._qos = 0.0
        self._overlap = 0.0
        self._residual_sum = 0.0
        self._used = np.zeros(self.n_uavs)
        self._residual = np.zeros(self.n_uavs)
        self._timeouts = 0
        self._version = 0

    def add(
        self,
        reward: float,
        support_rate: float,
        total_qos: float,
        overlap: float,
        energy_used_j: np.ndarray,
        residual_j: np.ndarray,
        timeouts: int = 0,
        policy_version: int = 0,
    ) -> None:
        """Add one step (the values after the step)."""
        self.steps += 1
        self._reward += float(reward)
        self._support += float(support_rate)
        self._qos += float(total_qos)
        self._overlap += float(overlap)
        self._used += np.asarray(energy_used_j, dtype=np.float64)
        self._residual = np.asarray(residual_j, dtype=np.float64).copy()
        self._residual_sum += float(self._residual.mean())
        self._timeouts += int(timeouts)
        self._version = max(self._version, int(policy_version))

    def summary(self, episode: int, mode: str, epsilon: float) -> EpisodeSummary:
        n = max(self.steps, 1)
        return EpisodeSummary(
            episode=int(episode),
            mode=mode,
            steps=self.steps,
            total_reward=self._reward,
            mean_support_rate=self._support / n,
            mean_total_qos=self._qos / n,
            mean_overlap=self._overlap / n,
            energy_consumed_j=tuple(float(v) for v in self._used),
            final_residual_j=tuple(float(v) for v in self._residual),
            mean_residual_j=self._residual_sum / n,
            move_timeouts=self._timeouts,
            epsilon=float(epsilon),
            policy_version=self._version,
        )
