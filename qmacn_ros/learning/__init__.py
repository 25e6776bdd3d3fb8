"""CTDE training (torch): replay buffer, classical MLPs, the actor-critic update, checkpoints."""

from qmacn_ros.learning.checkpoint import checkpoint_dict, load_checkpoint, save_checkpoint
from qmacn_ros.learning.classical import ClassicalActor, ClassicalCritic, matched_hidden, mlp_parameter_count
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.ctde import CTDELearner, act
from qmacn_ros.learning.networks import NetworkSizes, build_networks, parameter_counts
from qmacn_ros.learning.replay import Batch, ReplayBuffer

__all__ = [
    "Batch",
    "CTDELearner",
    "ClassicalActor",
    "ClassicalCritic",
    "NetworkSizes",
    "ReplayBuffer",
    "TrainingConfig",
    "act",
    "build_networks",
    "checkpoint_dict",
    "load_checkpoint",
    "matched_hidden",
    "mlp_parameter_count",
    "parameter_counts",
    "save_checkpoint",
]
