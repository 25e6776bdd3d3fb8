"""The NISQ cost of a profile's networks: qubits, parameters, blocks, gates, two-qubit gates and depth of
the actor (one UAV's; the M actors are alike) and the critic, as their exported circuits count them
(``quantum/qasm.py`` ``circuit_stats``). ``qmacn-qasm --stats`` and ``qmacn-env-info`` print it
(docs/quantum.md "Network cost of a profile")."""

from __future__ import annotations

from pathlib import Path

import torch

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.critic_input import critic_input_dim
from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.quantum.networks import QuantumActor, QuantumCritic
from qmacn_ros.quantum.qasm import circuit_stats
from qmacn_ros.schema import load_section


def network_dims(env: EnvConfig, training: TrainingConfig) -> tuple[int, int, int]:
    """(n_uavs, obs_dim, critic input): ``EnvConfig.obs_dim`` and ``state_dim`` or the width of the
    critic's summary (``training.critic_input``, learning/critic_input.py)."""
    m = env.world.n_uavs
    bins = training.critic_summary_bins
    return m, env.obs_dim, critic_input_dim(training.critic_input, m, env.state_dim, bins)


def network_stats(env: EnvConfig, actor: QNNConfig, critic: QNNConfig, training: TrainingConfig) -> dict:
    """:func:`circuit_stats` of the actor and the critic of these sections, with the UAV count."""
    n_uavs, obs_dim, critic_dim = network_dims(env, training)
    with torch.random.fork_rng():  # the networks' initial draws leave the caller's RNG as it was
        actor_net = QuantumActor(actor, obs_dim, 5)
        critic_net = QuantumCritic(critic, critic_dim)
    return {"n_uavs": n_uavs, "actor": circuit_stats(actor_net), "critic": circuit_stats(critic_net)}


def profile_network_stats(path: str | Path, env: EnvConfig | None = None) -> dict:
    """:func:`network_stats` of the profile at ``path`` (its env section, or ``env``: e.g. under
    --uavs/--users)."""
    return network_stats(env if env is not None else load_section(path, "env", EnvConfig),
                         load_section(path, "actor", QNNConfig), load_section(path, "critic", QNNConfig),
                         load_section(path, "training", TrainingConfig))


__all__ = ["network_dims", "network_stats", "profile_network_stats"]
