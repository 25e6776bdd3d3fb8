"""The fleet's networks, built deterministically so that agents and the learner agree on version 0.

Actor m is initialised from ``network_seed(seed, m)`` and the critic from ``network_seed(seed, M)``
(qmacn_ros.seeding, the global torch RNG is left untouched), exactly as
:func:`qmacn_ros.learning.build_networks` does for QMACN offline: an agent started with the same
``seed`` as the learner holds exactly the learner's initial actor ("version 0") before any
ActorParameters arrive, and both equal the offline run of that seed (tested).
"""

from __future__ import annotations

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.seeding import network_seed, seeded


def build_actor(config: QNNConfig, input_dim: int, n_actions: int, seed: int, uav_id: int) -> QuantumActor:
    """pi_theta_m of UAV ``uav_id`` with its deterministic initial parameters."""
    with seeded(network_seed(seed, uav_id)):
        return QuantumActor(config, input_dim, n_actions)


def build_critic(config: QNNConfig, input_dim: int, seed: int, n_uavs: int) -> QuantumCritic:
    """V_phi with its deterministic initial parameters."""
    with seeded(network_seed(seed, n_uavs)):
        return QuantumCritic(config, input_dim)
