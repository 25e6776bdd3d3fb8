"""The mobile-access world (numpy, no rclpy): 60 GHz links, UAV energy, GPS/wind noise, batched Dec-POMDP."""

from qmacn_ros.env.config import EnvConfig, NoiseMode, load_env_config, with_noise
from qmacn_ros.env.mobile_access import MOVES, N_ACTIONS, MobileAccessEnv, Observed, StepInfo, StepOutput

__all__ = [
    "MOVES",
    "N_ACTIONS",
    "EnvConfig",
    "MobileAccessEnv",
    "NoiseMode",
    "Observed",
    "StepInfo",
    "StepOutput",
    "load_env_config",
    "with_noise",
]
