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

One record of an episode, :class:`EpisodeRecord`, serves everything that holds one: the accumulator
gives it (:meth:`EpisodeAccumulator.record`), the sim publishes it (``qmacn_msgs/EpisodeMetrics``) and
writes it to ``summary.json`` (:meth:`EpisodeRecord.summary_entry`), the bag side reads it back
(:meth:`EpisodeRecord.from_msg`). A value of the whole fleet has the plain name, a per-UAV value ends in
``_per_uav``: ``energy_consumed_j`` is the fleet's total (summed over UAVs step by step, as the offline
``metrics.csv`` always had it), ``energy_consumed_j_per_uav`` and ``final_residual_j_per_uav`` the per-UAV
tuples (the message's arrays ``energy_consumed_j`` and ``final_residual_j``: :data:`MSG_PER_UAV`).

One row a episode in a CSV (the trainer's ``metrics.csv``, ``qmacn-analyze``'s ``episodes.csv``) and the
fleet's ``summary.json`` carry :data:`EPISODE_COLUMNS` (:meth:`EpisodeRecord.to_row`): the scalar fields by
their names, ``final_residual_j_per_uav`` as ``mean_final_residual_j`` (its mean over UAVs).
Columns written before these names (metrics.csv, eval_*.npz) are read through :data:`OLD_COLUMN_NAMES`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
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


#: the message's per-UAV arrays (msg_defs/msg/EpisodeMetrics.msg) and the record's names for them
MSG_PER_UAV = {"energy_consumed_j": "energy_consumed_j_per_uav",
               "final_residual_j": "final_residual_j_per_uav"}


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


@dataclass(frozen=True)
class EpisodeRecord:
    """The metrics of one episode (module docstring): the content of ``qmacn_msgs/EpisodeMetrics``."""

    episode: int
    mode: str                    # "training" or "inference" ("" offline)
    steps: int
    total_reward: float
    mean_support_rate: float
    mean_total_qos: float
    mean_overlap: float
    energy_consumed_j: float     # the fleet's total
    energy_consumed_j_per_uav: tuple[float, ...]
    final_residual_j_per_uav: tuple[float, ...]
    mean_residual_j: float
    move_timeouts: int
    epsilon: float
    policy_version: int

    @property
    def mean_final_residual_j(self) -> float:
        """The mean over UAVs of the final residual energy (an EPISODE_COLUMNS column)."""
        per_uav = self.final_residual_j_per_uav
        return float(uav_mean(per_uav)) if per_uav else float("nan")

    @classmethod
    def from_msg(cls, msg: Any) -> EpisodeRecord:
        """The record of an ``EpisodeMetrics`` message (rclpy's or a bag reader's; duck-typed)."""
        per_uav = {name: tuple(float(v) for v in getattr(msg, field)) for field, name in MSG_PER_UAV.items()}
        return cls(
            episode=int(msg.episode), mode=str(msg.mode), steps=int(msg.steps),
            total_reward=float(msg.total_reward), mean_support_rate=float(msg.mean_support_rate),
            mean_total_qos=float(msg.mean_total_qos), mean_overlap=float(msg.mean_overlap),
            energy_consumed_j=float(sum(per_uav["energy_consumed_j_per_uav"])), **per_uav,
            mean_residual_j=float(msg.mean_residual_j), move_timeouts=int(msg.move_timeouts),
            epsilon=float(msg.epsilon), policy_version=int(msg.policy_version))

    def msg_fields(self) -> dict[str, Any]:
        """The ``EpisodeMetrics`` fields (every one but the header), by the message's names."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "energy_consumed_j"}
        for field, name in MSG_PER_UAV.items():
            out[field] = out.pop(name)
        return out

    def to_row(self) -> dict[str, float]:
        """The :data:`EPISODE_COLUMNS` of the episode (one CSV row's metrics)."""
        return {name: getattr(self, name) for name in EPISODE_COLUMNS}

    def summary_entry(self) -> dict[str, Any]:
        """``summary.json``'s entry: every field (per-UAV tuples as lists) and ``mean_final_residual_j``."""
        entry = {f.name: getattr(self, f.name) for f in fields(self)}
        entry.update({name: list(entry[name]) for name in MSG_PER_UAV.values()})
        return {**entry, "mean_final_residual_j": self.mean_final_residual_j}

    def one_line(self) -> str:
        """The per-episode log line."""
        return (
            f"episode {self.episode} [{self.mode}] steps={self.steps} reward={self.total_reward:.4f} "
            f"support={self.mean_support_rate:.3f} qos={self.mean_total_qos:.3f} "
            f"overlap={self.mean_overlap:.3f} energy={self.energy_consumed_j:.0f}J "
            f"timeouts={self.move_timeouts} eps={self.epsilon:.3f} policy=v{self.policy_version}"
        )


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

    def record(self, episode: int, mode: str = "", epsilon: float = 0.0, b: int = 0) -> EpisodeRecord:
        """The record of episode ``b`` accumulated here, numbered ``episode``, played in ``mode``."""
        support, qos, overlap, residual = self._means()
        return EpisodeRecord(
            episode=int(episode), mode=mode, steps=int(self.steps[b]), total_reward=float(self._reward[b]),
            mean_support_rate=float(support[b]), mean_total_qos=float(qos[b]), mean_overlap=float(overlap[b]),
            energy_consumed_j=float(self._used_total[b]),
            energy_consumed_j_per_uav=tuple(float(v) for v in self._used[b]),
            final_residual_j_per_uav=tuple(float(v) for v in self._final[b]),
            mean_residual_j=float(residual[b]), move_timeouts=int(self._timeouts[b]), epsilon=float(epsilon),
            policy_version=int(self._version[b]))
