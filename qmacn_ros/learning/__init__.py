"""CTDE training (torch): replay buffer, classical MLPs, the actor-critic update, checkpoints."""

from qmacn_ros.learning.actions import act, select_actions
from qmacn_ros.learning.algorithms import (
    ALGORITHM_NAMES,
    ALGORITHMS,
    NetworkSizes,
    build_actor,
    build_critic,
    build_networks,
    parameter_counts,
)
from qmacn_ros.learning.batched import BatchedLearner
from qmacn_ros.learning.checkpoint import checkpoint_dict, load_checkpoint, save_checkpoint
from qmacn_ros.learning.classical import ClassicalActor, ClassicalCritic, matched_hidden, mlp_parameter_count
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.ctde import CTDELearner
from qmacn_ros.learning.replay import Batch, ReplayBuffer, RunReplay

__all__ = [
    "ALGORITHMS",
    "ALGORITHM_NAMES",
    "Batch",
    "BatchedLearner",
    "CTDELearner",
    "ClassicalActor",
    "ClassicalCritic",
    "NetworkSizes",
    "ReplayBuffer",
    "RunReplay",
    "TrainingConfig",
    "act",
    "build_actor",
    "build_critic",
    "build_networks",
    "checkpoint_dict",
    "load_checkpoint",
    "matched_hidden",
    "mlp_parameter_count",
    "parameter_counts",
    "save_checkpoint",
    "select_actions",
]
