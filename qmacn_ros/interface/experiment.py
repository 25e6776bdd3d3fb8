"""The ``experiment:`` section of a profile: what qmacn-experiment runs (paper section 6)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from qmacn_ros.env.config import NoiseMode
from qmacn_ros.interface.benchmarks import BENCHMARK_NAMES, MAIN_BENCHMARKS
from qmacn_ros.schema import ConfigError, bounded

Benchmark = Literal[BENCHMARK_NAMES]  # type: ignore[valid-type]
ALL_BENCHMARKS: tuple[str, ...] = MAIN_BENCHMARKS  # the default list: the paper's six


@dataclass(frozen=True)
class QuickConfig:
    """What ``--quick`` shrinks (a smoke test of the whole pipeline, not a result)."""

    episodes: int = bounded(6, ge=1)
    seeds: int = bounded(2, ge=1)
    episode_s: float = bounded(300.0, gt=0.0, doc="episode length T during --quick")
    hidden_sweep: tuple[int, ...] = bounded((2, 64), ge=1)
    learning_rates: tuple[float, ...] = bounded((1e-2,), gt=0.0)
    inference_episodes: int = bounded(2, ge=1)
    learning_starts: int = bounded(32, ge=1)
    parallel_episodes: int = bounded(2, ge=1)
    n_users: int = bounded(25, ge=1)


@dataclass(frozen=True)
class ExperimentConfig:
    """Benchmarks, seeds and studies of qmacn-experiment (docs/training.md "Experiment")."""

    episodes: int = bounded(10_000, ge=1, doc="training epochs per run (one epoch = one episode)")
    seeds: int = bounded(5, ge=1)
    seed_base: int = bounded(0, ge=0)
    benchmarks: tuple[Benchmark, ...] = ALL_BENCHMARKS
    hidden_sweep: tuple[int, ...] = bounded(
        (1, 2, 4, 8, 16, 32, 64, 128), ge=1, doc="CMARL hidden widths of Fig. with_classical_NN (ideal env)"
    )
    learning_rates: tuple[float, ...] = bounded(
        (1e-2, 1e-4), gt=0.0, doc="extra actor learning rates of Fig. lr (QMACN, ideal)"
    )
    inference_episodes: int = bounded(100, ge=1, doc="episodes per trained policy in the noisy env")
    inference_noise: NoiseMode = "dual"
    static_placement: bool = True
    final_fraction: float = bounded(0.1, gt=0.0, le=1.0, doc="last share of episodes used for final values")
    smoothing: int = bounded(50, ge=1, doc="moving-average window (episodes) of the curves")
    quick: QuickConfig = field(default_factory=QuickConfig)

    def __post_init__(self) -> None:
        if len(set(self.benchmarks)) != len(self.benchmarks):
            raise ConfigError("benchmarks", "lists a benchmark twice")
        if not self.benchmarks:
            raise ConfigError("benchmarks", "must list at least one benchmark")
