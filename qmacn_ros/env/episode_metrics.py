"""Per-episode metrics (paper section 6): one accumulator for the offline rollouts, the sim and the bag.

The names are the fields of ``qmacn_msgs/EpisodeMetrics`` (msg_defs/msg/EpisodeMetrics.msg). Over the
steps ``t = 1..T`` an episode plays (a step counts while its episode is active: offline, an episode whose
batteries are all empty stops counting):

* ``steps``               T
* ``total_reward``        sum_t r_t (Eq. (reward))
* ``mean_support_rate``   mean_t of the share of users served
* ``mean_total_qos``      mean_t of sum_mn c_mn q_mn
* ``mean_overlap``        mean_t of the overlap rate tau
* ``energy_consumed_j``   per UAV, sum_t of the energy used in step t
* ``final_residual_j``    per UAV, residual energy after the last step
* ``mean_residual_j``     mean over UAVs and steps of the residual energy after each step
* ``move_timeouts``       moves played as hover because they did not arrive in time (fleet only)
* ``policy_version``      newest actor parameter version the agents used (fleet only)

One row a episode in a CSV (the trainer's ``metrics.csv``, ``qmacn-analyze``'s ``episodes.csv``) and the
fleet's ``summary.json`` carry :data:`EPISODE_COLUMNS`: the scalar fields by their names, the per-UAV
``energy_consumed_j`` as the fleet's total (summed over UAVs; a per-UAV list in the message and in
``summary.json``), ``final_residual_j`` as ``mean_final_residual_j`` (its mean over UAVs).
Columns written before these names (metrics.csv, eval_*.npz) are read through :data:`OLD_COLUMN_NAMES`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from qmacn_ros.env.mobile_access import StepOutput

#: the per-episode scalar columns shared by metrics.csv, episodes.csv and summary.json, in CSV order
EPISODE_COLUMNS = (
    "total_reward",
    "mean_support_rate",
    "mean_total_qos",
    "mean_overlap",
    "energy_consumed_j",
    "mean_residual_j",
    "mean_final_residual_j",
)

#: the names metrics.csv and eval_*.npz used before EPISODE_COLUMNS (read only; never written)
OLD_COLUMN_NAMES = {
    "support_rate": "mean_support_rate",
    "total_qos": "mean_total_qos",
    "overlap": "mean_overlap",
    "energy_used_j": "energy_consumed_j",
    "energy_avg_j": "mean_residual_j",
    "energy_final_j": "mean_final_residual_j",
}

V = TypeVar("V")


def current_names(columns: Mapping[str, V]) -> dict[str, V]:
    """``columns`` with the old column names (:data:`OLD_COLUMN_NAMES`) replaced by the current ones."""
    return {OLD_COLUMN_NAMES.get(k, k): v for k, v in columns.items()}


def uav_mean(per_uav: Any) -> np.ndarray:
    """The mean over UAVs (the last axis) of a per-UAV energy, e.g. ``mean_final_residual_j``."""
    return np.asarray(per_uav, dtype=np.float64).mean(axis=-1)


@dataclass(frozen=True)
class StepMetrics:
    """What the episode metrics need of one step (leading batch dim)."""

    reward: np.ndarray          # (B,)
    support_rate: np.ndarray    # (B,)
    total_qos: np.ndarray       # (B,)
    overlap: np.ndarray         # (B,)
    energy_used_j: np.ndarray   # (B, M)
    energy_j: np.ndarray        # (B, M) residual after the step

    @staticmethod
    def of(out: StepOutput) -> StepMetrics:
        i = out.info
        return StepMetrics(out.reward, i.support_rate, i.total_qos, i.overlap, i.energy_used_j, i.energy_j)


class EpisodeAccumulator:
    """Sums the steps of B episodes side by side into their per-episode metrics (module docstring)."""

    def __init__(self, batch: int, n_uavs: int) -> None:
        self.batch, self.n_uavs = batch, n_uavs
        self.reset()

    def reset(self) -> None:
        b, m = self.batch, self.n_uavs
        self.steps = np.zeros(b)
        self._reward, self._support, self._qos, self._overlap = (np.zeros(b) for _ in range(4))
        self._residual_sum = np.zeros(b)
        self._used = np.zeros((b, m))
        self._used_total = np.zeros(b)  # summed per step over UAVs, as metrics.csv always has
        self._final = np.zeros((b, m))
        self._timeouts = np.zeros(b, dtype=np.int64)
        self._version = np.zeros(b, dtype=np.int64)

    def add(self, step: StepMetrics, active: np.ndarray | None = None, timeouts: int = 0,
            policy_version: int = 0) -> None:
        """Add one step (the values after it) to the episodes that are ``active`` (B,) bool (default all)."""
        on = np.ones(self.batch, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        w = on.astype(float)
        used = np.asarray(step.energy_used_j, dtype=np.float64)
        residual = np.asarray(step.energy_j, dtype=np.float64)
        self._reward += w * step.reward
        self._support += w * step.support_rate
        self._qos += w * step.total_qos
        self._overlap += w * step.overlap
        self._used += w[:, None] * used
        self._used_total += w * used.sum(axis=1)
        self._residual_sum += w * residual.mean(axis=1)
        self.steps += w
        self._final = np.where(on[:, None], residual, self._final)
        self._timeouts += np.where(on, int(timeouts), 0)
        self._version = np.where(on, np.maximum(self._version, int(policy_version)), self._version)

    def _means(self) -> tuple[np.ndarray, ...]:
        n = np.maximum(self.steps, 1.0)
        return self._support / n, self._qos / n, self._overlap / n, self._residual_sum / n

    def columns(self) -> dict[str, np.ndarray]:
        """:data:`EPISODE_COLUMNS` of the B episodes, (B,) each."""
        support, qos, overlap, residual = self._means()
        return {
            "total_reward": self._reward.copy(),
            "mean_support_rate": support,
            "mean_total_qos": qos,
            "mean_overlap": overlap,
            "energy_consumed_j": self._used_total.copy(),
            "mean_residual_j": residual,
            "mean_final_residual_j": uav_mean(self._final),
        }

    def fields(self, b: int = 0) -> dict[str, Any]:
        """The ``EpisodeMetrics`` fields of episode ``b`` accumulated here (not episode, mode, epsilon)."""
        support, qos, overlap, residual = self._means()
        return {
            "steps": int(self.steps[b]),
            "total_reward": float(self._reward[b]),
            "mean_support_rate": float(support[b]),
            "mean_total_qos": float(qos[b]),
            "mean_overlap": float(overlap[b]),
            "energy_consumed_j": tuple(float(v) for v in self._used[b]),
            "final_residual_j": tuple(float(v) for v in self._final[b]),
            "mean_residual_j": float(residual[b]),
            "move_timeouts": int(self._timeouts[b]),
            "policy_version": int(self._version[b]),
        }
