"""The algorithm registry (:data:`ALGORITHMS`) and the builders of an algorithm's M actors and centralized
critic (one function for every caller).

The offline trainer, the learner node and the agents build their networks here, so that the same
profile, algorithm and seed give bit-identical initial networks everywhere: actor m is initialised
from ``network_seed(seed, m)`` and the critic from ``network_seed(seed, M)`` (qmacn_ros.seeding), each
on its own seeded RNG (the global torch RNG is left untouched).

Algorithms (:data:`ALGORITHMS`) name an actor kind and a critic kind: QMACN (quantum / quantum, the
paper), CMARL (MLP / MLP, the paper's classical baseline) and the controls that separate "quantum"
from architecture (docs/training.md "Controls"). MLP widths are matched to the QNNs' parameter counts
when ``training.classical_hidden`` is 0 (paper section 6-A "Benchmark": "the same number of model
parameters"). "random" (the random walk) has no networks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from torch import nn

from qmacn_ros.learning.classical import (
    BoundedClassicalActor,
    ClassicalActor,
    ClassicalCritic,
    ConstantCritic,
    matched_hidden,
)
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.critic_input import SummarizedCritic, UavSummary, critic_input_dim
from qmacn_ros.seeding import network_seed, seeded

ActorKind = Literal["quantum", "mlp", "mlp_bounded"]
CriticKind = Literal["quantum", "mlp", "constant"]


@dataclass(frozen=True)
class Recipe:
    """Which actor and critic an algorithm trains."""

    actor: ActorKind
    critic: CriticKind
    description: str


#: every trainable algorithm; "random" (no networks) is the random walk
ALGORITHMS: dict[str, Recipe] = {
    "qmacn": Recipe("quantum", "quantum", "QMACN: quantum actors, quantum centralized critic (the paper)"),
    "cmarl": Recipe("mlp", "mlp", "CMARL: MLP actors and critic (the paper's classical baseline)"),
    "mlp_bounded": Recipe("mlp_bounded", "mlp",
                          "control: MLP actors with logits bounded by beta_a like the QNN's, MLP critic"),
    "qmacn_mlp_critic": Recipe("quantum", "mlp", "control: quantum actors, MLP critic"),
    "cmarl_quantum_critic": Recipe("mlp", "quantum", "control: MLP actors, quantum critic"),
    "qmacn_constant_critic": Recipe("quantum", "constant",
                                    "control: quantum actors, a constant baseline V(s) = b as the critic"),
}
RANDOM = "random"
ALGORITHM_NAMES: tuple[str, ...] = (*ALGORITHMS, RANDOM)


@dataclass(frozen=True)
class NetworkSizes:
    """Dimensions of the networks of one fleet."""

    n_uavs: int
    obs_dim: int
    state_dim: int
    n_actions: int = 5


def recipe(algo: str) -> Recipe:
    """The recipe of ``algo``; a ValueError names the algorithms that have networks."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo: networks exist for {', '.join(ALGORITHMS)}; got {algo!r}")
    return ALGORITHMS[algo]


def critic_dim(training: TrainingConfig, sizes: NetworkSizes) -> int:
    """Inputs of the critic network itself: 2 M N, or the summary's M (1 + H) (``training.critic_input``)."""
    bins = training.critic_summary_bins
    return critic_input_dim(training.critic_input, sizes.n_uavs, sizes.state_dim, bins)


def _quantum_counts(actor_cfg: Any, critic_cfg: Any, training: TrainingConfig,
                    sizes: NetworkSizes) -> tuple[int, int]:
    from qmacn_ros.quantum import QuantumActor, QuantumCritic

    with seeded(0):
        return (QuantumActor(actor_cfg, sizes.obs_dim, sizes.n_actions).num_parameters(),
                QuantumCritic(critic_cfg, critic_dim(training, sizes)).num_parameters())


def classical_widths(actor_cfg: Any, critic_cfg: Any, training: TrainingConfig,
                     sizes: NetworkSizes) -> tuple[int, int]:
    """Hidden widths (actor, critic) of the MLPs: the configured one, or matched to the QNN counts."""
    if training.classical_hidden > 0:
        return training.classical_hidden, training.classical_hidden
    actor_count, critic_count = _quantum_counts(actor_cfg, critic_cfg, training, sizes)
    layers = training.classical_hidden_layers
    return (matched_hidden(sizes.obs_dim, sizes.n_actions, actor_count, layers),
            matched_hidden(critic_dim(training, sizes), 1, critic_count, layers))


def build_actor(algo: str, actor_cfg: Any, critic_cfg: Any, training: TrainingConfig, sizes: NetworkSizes,
                seed: int, uav_id: int) -> nn.Module:
    """pi_theta_m of UAV ``uav_id`` with its deterministic initial parameters."""
    kind = recipe(algo).actor
    with seeded(network_seed(seed, uav_id)):
        if kind == "quantum":
            from qmacn_ros.quantum import QuantumActor

            return QuantumActor(actor_cfg, sizes.obs_dim, sizes.n_actions)
    width = classical_widths(actor_cfg, critic_cfg, training, sizes)[0]
    layers = training.classical_hidden_layers
    with seeded(network_seed(seed, uav_id)):
        if kind == "mlp_bounded":
            return BoundedClassicalActor(sizes.obs_dim, sizes.n_actions, width, actor_cfg.beta, layers)
        return ClassicalActor(sizes.obs_dim, sizes.n_actions, width, layers)


def build_critic(algo: str, actor_cfg: Any, critic_cfg: Any, training: TrainingConfig, sizes: NetworkSizes,
                 seed: int) -> nn.Module:
    """V_phi with its deterministic initial parameters; with ``training.critic_input: uav_summary`` a
    :class:`SummarizedCritic` (it takes the full state and reads its summary)."""
    kind = recipe(algo).critic
    if kind == "constant":
        return ConstantCritic(sizes.state_dim)
    dim = critic_dim(training, sizes)
    if kind == "quantum":
        from qmacn_ros.quantum import QuantumCritic

        with seeded(network_seed(seed, sizes.n_uavs)):
            critic: nn.Module = QuantumCritic(critic_cfg, dim)
    else:
        width = classical_widths(actor_cfg, critic_cfg, training, sizes)[1]
        with seeded(network_seed(seed, sizes.n_uavs)):
            critic = ClassicalCritic(dim, width, training.classical_hidden_layers)
    if training.critic_input == "full":
        return critic
    return SummarizedCritic(critic, UavSummary(sizes.n_uavs, sizes.state_dim, training.critic_summary_bins))


def build_networks(algo: str, actor_cfg: Any, critic_cfg: Any, training: TrainingConfig,
                   sizes: NetworkSizes, seed: int) -> tuple[list[nn.Module], nn.Module]:
    """The M actors and the critic of ``algo``, initialised deterministically from ``seed``."""
    actors = [build_actor(algo, actor_cfg, critic_cfg, training, sizes, seed, m) for m in range(sizes.n_uavs)]
    return actors, build_critic(algo, actor_cfg, critic_cfg, training, sizes, seed)


def parameter_counts(actors: list[nn.Module], critic: nn.Module) -> dict[str, int]:
    """Trainable parameters of one actor and of the critic."""
    return {"actor": int(actors[0].num_parameters()), "critic": int(critic.num_parameters())}
