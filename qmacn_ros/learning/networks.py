"""Build the M actors and the centralized critic for an algorithm (qmacn: QNNs, cmarl: MLPs).

CMARL's hidden width is matched to the QNNs' parameter counts when ``training.classical_hidden`` is 0
(paper section 6-A "Benchmark": "we set the same number of model parameters").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import torch
from torch import nn

from qmacn_ros.learning.classical import ClassicalActor, ClassicalCritic, matched_hidden
from qmacn_ros.learning.config import TrainingConfig

Algo = Literal["qmacn", "cmarl", "random"]


@dataclass(frozen=True)
class NetworkSizes:
    """Dimensions of the networks of one fleet."""

    n_uavs: int
    obs_dim: int
    state_dim: int
    n_actions: int = 5


def build_quantum(actor_cfg: Any, critic_cfg: Any, sizes: NetworkSizes) -> tuple[list[nn.Module], nn.Module]:
    """M QuantumActor(o_m) and one QuantumCritic(s)."""
    from qmacn_ros.quantum import QuantumActor, QuantumCritic

    actors = [QuantumActor(actor_cfg, sizes.obs_dim, sizes.n_actions) for _ in range(sizes.n_uavs)]
    return actors, QuantumCritic(critic_cfg, sizes.state_dim)


def classical_widths(actor_cfg: Any, critic_cfg: Any, training: TrainingConfig,
                     sizes: NetworkSizes) -> tuple[int, int]:
    """Hidden widths (actor, critic) of CMARL: the configured one, or matched to the QNN counts."""
    if training.classical_hidden > 0:
        return training.classical_hidden, training.classical_hidden
    q_actors, q_critic = build_quantum(actor_cfg, critic_cfg, sizes)
    layers = training.classical_hidden_layers
    return (matched_hidden(sizes.obs_dim, sizes.n_actions, q_actors[0].num_parameters(), layers),
            matched_hidden(sizes.state_dim, 1, q_critic.num_parameters(), layers))


def build_networks(algo: Algo, actor_cfg: Any, critic_cfg: Any, training: TrainingConfig,
                   sizes: NetworkSizes, seed: int) -> tuple[list[nn.Module], nn.Module]:
    """Actors and critic of ``algo``, initialised deterministically from ``seed``."""
    if algo not in ("qmacn", "cmarl"):
        raise ValueError(f"algo: networks exist for qmacn and cmarl only, got {algo!r}")
    widths = classical_widths(actor_cfg, critic_cfg, training, sizes) if algo == "cmarl" else None
    torch.manual_seed(seed)
    if algo == "qmacn":
        return build_quantum(actor_cfg, critic_cfg, sizes)
    assert widths is not None
    layers = training.classical_hidden_layers
    actors: list[nn.Module] = [ClassicalActor(sizes.obs_dim, sizes.n_actions, widths[0], layers)
                               for _ in range(sizes.n_uavs)]
    return actors, ClassicalCritic(sizes.state_dim, widths[1], layers)


def parameter_counts(actors: list[nn.Module], critic: nn.Module) -> dict[str, int]:
    """Trainable parameters of one actor and of the critic."""
    return {"actor": int(actors[0].num_parameters()), "critic": int(critic.num_parameters())}

