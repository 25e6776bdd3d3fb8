"""ProjectConfig: a whole profile (sections env, actor, critic, training, experiment)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.experiments.config import ExperimentConfig
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.schema import build, load_yaml, to_dict


@dataclass(frozen=True)
class ProjectConfig:
    """The five sections of ``config/<profile>.yaml``, each validated by its own dataclass."""

    env: EnvConfig = field(default_factory=EnvConfig)
    actor: QNNConfig = field(default_factory=QNNConfig)
    critic: QNNConfig = field(default_factory=QNNConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)


def project_config(data: dict[str, Any]) -> ProjectConfig:
    """Validate a plain mapping of sections (missing sections take their defaults)."""
    return build(ProjectConfig, {k: ({} if v is None else v) for k, v in data.items()}, "")


def load_config(path: str | Path) -> ProjectConfig:
    """Load and validate the profile at ``path``; errors are ConfigError naming the dotted key."""
    return project_config(load_yaml(path))


def config_dict(config: ProjectConfig) -> dict[str, Any]:
    """Plain (YAML/checkpoint-ready) form of a ProjectConfig."""
    return to_dict(config)
