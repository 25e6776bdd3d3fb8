"""Scale as an input: a profile with ``--uavs M --users N`` (docs/environment.md "Scale profiles").

Overriding the two counts gives the profile one would write with them: the same ProjectConfig, hence the
same env digest (``env_digest``). The map and everything else stay the profile's; the shipped scale
profiles (config/scale8.yaml, scale16.yaml, scale32.yaml) grow the map with the fleet.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import yaml

from qmacn_ros.env.config import with_scale
from qmacn_ros.interface.profile import ProjectConfig, load_config
from qmacn_ros.schema import to_dict


def scaled(project: ProjectConfig, n_uavs: int | None = None, n_users: int | None = None) -> ProjectConfig:
    """``project`` with ``n_uavs`` UAVs and ``n_users`` users (None keeps the profile's number); a count
    outside the world's bounds is a ConfigError naming the field and its flag. The networks' qubits do
    not change with the scale (the qubit count is the native kernel's one limit, NATIVE_MAX_QUBITS), their
    input sizes do: an actor reads 3 + M numbers, the critic 2 M N."""
    env = with_scale(project.env, n_uavs, n_users)
    return project if env is project.env else dataclasses.replace(project, env=env)


def load_scaled(path: str | Path, n_uavs: int | None = None, n_users: int | None = None) -> ProjectConfig:
    """The profile at ``path`` (``load_config``, the one loader), counts overridden (:func:`scaled`)."""
    return scaled(load_config(path), n_uavs, n_users)


def write_profile(project: ProjectConfig, path: str | Path) -> Path:
    """Write every section of ``project`` as a profile YAML that ``load_config`` reads back equal: the
    fleet's profile under ``--uavs`` / ``--users`` (every node loads this one file)."""
    path = Path(path)
    path.write_text("# written by qmacn_ros.interface.scale.write_profile (fleet.sh --uavs/--users)\n"
                    + yaml.safe_dump(to_dict(project), sort_keys=False))
    return path
