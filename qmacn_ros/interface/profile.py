"""The profile every process loads: ProjectConfig (sections env, actor, critic, training, experiment,
geodetic_origin), its loader, where a node's profile comes from (resolve_profile), and the env section's
digest."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.interface.experiment import ExperimentConfig
from qmacn_ros.interface.geodesy import GeodeticOrigin
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.schema import build, load_yaml, to_dict


@dataclass(frozen=True)
class ProjectConfig:
    """The sections of ``config/<profile>.yaml``, each validated by its own dataclass. ``geodetic_origin``
    (where the map lies on the Earth, for the sim's NavSatFix) is ROS presentation only: outside the env
    digest and left out of :func:`config_dict`."""

    env: EnvConfig = field(default_factory=EnvConfig)
    actor: QNNConfig = field(default_factory=QNNConfig)
    critic: QNNConfig = field(default_factory=QNNConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    geodetic_origin: GeodeticOrigin = field(default_factory=GeodeticOrigin)


def project_config(data: dict[str, Any]) -> ProjectConfig:
    """Validate a plain mapping of sections (missing sections take their defaults)."""
    return build(ProjectConfig, {k: ({} if v is None else v) for k, v in data.items()}, "")


def load_config(path: str | Path) -> ProjectConfig:
    """Load and validate the profile at ``path``; errors are ConfigError naming the dotted key."""
    return project_config(load_yaml(path))


#: sections that change nothing a run computes: left out of the recorded profile (experiment stamps,
#: checkpoints), so setting them neither changes an offline run's record nor refuses an experiment folder
PRESENTATION_SECTIONS = ("geodetic_origin",)


def config_dict(config: ProjectConfig) -> dict[str, Any]:
    """Plain (YAML/checkpoint-ready) form of a ProjectConfig, without the ``PRESENTATION_SECTIONS``."""
    return {k: v for k, v in to_dict(config).items() if k not in PRESENTATION_SECTIONS}


def env_digest(config: EnvConfig) -> str:
    """A short hash (16 hex digits of SHA-256) of the canonical env section: every field of ``config``
    as sorted JSON (docs/fleet.md "Environment digest"): the sim sends it with every observation and
    experience, the learner with every parameter packet, and a receiver whose own digest differs drops
    the data (counted, logged) rather than normalise it with another profile's scales."""
    canonical = json.dumps(to_dict(config), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


# Where the nodes' profile comes from: the ``profile`` parameter, else the embedded default.
SOURCE_PROFILE = Path(__file__).resolve().parents[2] / "config" / "default.yaml"


def resolve_profile(path: str) -> Path:
    """``path`` if given, else the installed share/qmacn_ros/config/default.yaml (else the source tree's)."""
    if path:
        return Path(path).expanduser()
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:  # no ROS prefix on the path: the source tree's profile
        return SOURCE_PROFILE
    try:
        installed = Path(get_package_share_directory("qmacn_ros")) / "config" / "default.yaml"
    except PackageNotFoundError:
        return SOURCE_PROFILE
    return installed if installed.is_file() else SOURCE_PROFILE
