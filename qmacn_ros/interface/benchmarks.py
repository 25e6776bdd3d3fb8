"""Every benchmark an experiment can list (``experiment.benchmarks``), defined once.

A benchmark is an algorithm (qmacn_ros.learning.algorithms.ALGORITHMS, or "random") trained in one
noise mode of one noise regime (None: the profile's, qmacn_ros.env.config), plus overrides. The main
six are the paper's Table "Comparative Analysis of QMACN"; the "strong" ones train in the strong noise
regime (docs/environment.md "Noise regimes"); the controls separate "quantum" from architecture
(docs/training.md "Controls"); ``qmacn_summary`` is QMACN whose critic reads the fixed-size
``uav_summary`` of the state (``training.critic_input``, docs/training.md "Critic input").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from qmacn_ros.env.config import NoiseMode


@dataclass(frozen=True)
class Benchmark:
    algo: str
    noise: NoiseMode
    label: str
    regime: Literal["paper", "strong"] | None = None
    classical_hidden: int | None = None
    critic_input: Literal["full", "uav_summary"] | None = None  # None: the profile's training.critic_input


BENCHMARKS: dict[str, Benchmark] = {
    # the paper's benchmarks
    "qmacn": Benchmark("qmacn", "none", "QMACN"),
    "qmacn_state": Benchmark("qmacn", "state", "QMACN w/ state noise"),
    "qmacn_action": Benchmark("qmacn", "action", "QMACN w/ action noise"),
    "qmacn_dual": Benchmark("qmacn", "dual", "QMACN w/ dual noise"),
    "cmarl": Benchmark("cmarl", "none", "CMARL"),
    "random": Benchmark("random", "none", "Random walk"),
    # trained in the strong noise regime
    "qmacn_state_strong": Benchmark("qmacn", "state", "QMACN w/ strong state noise", regime="strong"),
    "qmacn_action_strong": Benchmark("qmacn", "action", "QMACN w/ strong action noise", regime="strong"),
    "qmacn_dual_strong": Benchmark("qmacn", "dual", "QMACN w/ strong dual noise", regime="strong"),
    # controls
    "cmarl_w64": Benchmark("cmarl", "none", "CMARL width 64 (the paper's pick)", classical_hidden=64),
    "mlp_bounded": Benchmark("mlp_bounded", "none", "MLP actors, logits bounded by beta_a"),
    "qmacn_mlp_critic": Benchmark("qmacn_mlp_critic", "none", "QMACN actors, MLP critic"),
    "cmarl_quantum_critic": Benchmark("cmarl_quantum_critic", "none", "CMARL actors, quantum critic"),
    "qmacn_constant_critic": Benchmark("qmacn_constant_critic", "none", "QMACN actors, constant baseline"),
    "qmacn_summary": Benchmark("qmacn", "none", "QMACN, uav_summary critic input",
                               critic_input="uav_summary"),
}
BENCHMARK_NAMES: tuple[str, ...] = tuple(BENCHMARKS)
MAIN_BENCHMARKS: tuple[str, ...] = ("qmacn", "qmacn_state", "qmacn_action", "qmacn_dual", "cmarl", "random")
STRONG_BENCHMARKS: tuple[str, ...] = ("qmacn_state_strong", "qmacn_action_strong", "qmacn_dual_strong")
CONTROL_BENCHMARKS: tuple[str, ...] = ("cmarl_w64", "mlp_bounded", "qmacn_mlp_critic", "cmarl_quantum_critic",
                                       "qmacn_constant_critic", "qmacn_summary")
LABELS: dict[str, str] = {name: b.label for name, b in BENCHMARKS.items()}
