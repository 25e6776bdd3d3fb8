"""What one training run is (RunSpec) and where its files live."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from qmacn_ros.env.config import NoiseMode
from qmacn_ros.seeding import ACTION, EVAL_ACTION, EVAL_EPISODE, TRAIN_EPISODE, UPDATE, derive_seed


@dataclass(frozen=True)
class RunSpec:
    """One training run: algorithm, training noise, seed, length and per-run overrides."""

    name: str  # benchmark / study name, e.g. "qmacn_dual", "cmarl_w16", "qmacn_lr0.01"
    algo: str  # qmacn_ros.learning.algorithms.ALGORITHM_NAMES
    noise: NoiseMode
    seed: int
    episodes: int
    lr_actor: float | None = None
    classical_hidden: int | None = None
    regime: Literal["paper", "strong"] | None = None  # noise regime; None: the profile's
    critic_input: Literal["full", "uav_summary"] | None = None  # training.critic_input; None: the profile's

    def directory(self, root: Path) -> Path:
        return Path(root) / "runs" / self.name / f"seed{self.seed}"


__all__ = ["ACTION", "EVAL_ACTION", "EVAL_EPISODE", "TRAIN_EPISODE", "UPDATE", "RunSpec",
           "derive_seed"]
