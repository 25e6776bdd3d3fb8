"""The fleet's networks, built deterministically so that agents and the learner agree on version 0.

Actor m is initialised from the torch seed derived from ``(seed, m)`` and the critic from ``(seed, M)``,
inside :func:`torch.random.fork_rng` (the global torch RNG is left untouched). An agent started with
the same ``seed`` as the learner therefore holds exactly the learner's initial actor ("version 0")
before any ActorParameters arrive.
"""

from __future__ import annotations

import numpy as np
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic


def _torch_seed(seed: int, index: int) -> int:
    return int(np.random.SeedSequence((int(seed), int(index), 0x51AC)).generate_state(1, np.uint64)[0] >> 1)


def build_actor(config: QNNConfig, input_dim: int, n_actions: int, seed: int, uav_id: int) -> QuantumActor:
    """pi_theta_m of UAV ``uav_id`` with its deterministic initial parameters."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(_torch_seed(seed, uav_id))
        return QuantumActor(config, input_dim, n_actions)


def build_critic(config: QNNConfig, input_dim: int, seed: int, n_uavs: int) -> QuantumCritic:
    """V_phi with its deterministic initial parameters."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(_torch_seed(seed, n_uavs))
        return QuantumCritic(config, input_dim)
