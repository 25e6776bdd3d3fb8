"""What one training run is (RunSpec) and where its files live."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

Algo = Literal["qmacn", "cmarl", "random"]
Noise = Literal["none", "state", "action", "dual"]


@dataclass(frozen=True)
class RunSpec:
    """One training run: algorithm, training noise, seed, length and per-run overrides."""

    name: str  # benchmark / study name, e.g. "qmacn_dual", "cmarl_h64", "qmacn_lr0.01"
    algo: Algo
    noise: Noise
    seed: int
    episodes: int
    lr_actor: float | None = None
    classical_hidden: int | None = None

    def directory(self, root: Path) -> Path:
        return Path(root) / "runs" / self.name / f"seed{self.seed}"


def derive_seed(*key: int) -> int:
    """A 63-bit seed that is a pure function of the integers ``key``."""
    return int(np.random.SeedSequence([int(k) for k in key]).generate_state(2, np.uint64)[0] >> np.uint64(1))


# Tags of the independent random streams of a run (derive_seed(seed, tag, index)).
TRAIN_EPISODE, ACTION, UPDATE, EVAL_EPISODE, EVAL_ACTION = 1, 2, 3, 4, 5
