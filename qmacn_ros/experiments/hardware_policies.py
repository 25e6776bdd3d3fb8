"""Trained fleets for the hardware study: policy files, checkpoints and run folders, loaded as actors."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from qmacn_ros.env import N_ACTIONS
from qmacn_ros.env.config import EnvConfig, with_noise
from qmacn_ros.interface import policy_file
from qmacn_ros.interface.profile import project_config
from qmacn_ros.quantum import QuantumActor
from qmacn_ros.schema import ConfigError


@dataclass(frozen=True)
class TrainedFleet:
    """The M quantum actors of one trained run, its env (noise off: the ideal env) and its run seed."""

    label: str
    path: str
    seed: int
    env: EnvConfig
    actors: tuple[QuantumActor, ...]


def _checkpoint_path(path: Path) -> Path:
    return path / "final.pt" if path.is_dir() else path


def load_fleet(spec: str, key: str = "eval.policies") -> TrainedFleet:
    """The fleet of a policy file, a checkpoint or a run folder (its final.pt); ConfigError naming ``key``."""
    file = _checkpoint_path(Path(spec))
    if not file.is_file():
        raise ConfigError(key, f"{spec}: no such policy file, checkpoint or run folder (with final.pt)")
    try:
        data, kind = policy_file.read_policy(file)   # the one reader of policy files and checkpoints
    except ValueError as exc:
        raise ConfigError(key, str(exc)) from exc
    if not isinstance(data.get("config"), dict):
        raise ConfigError(key, f"{file}: holds no profile (config) to build its networks from")
    project = project_config(dict(data["config"]))
    env = with_noise(project.env, "none")
    actors = []
    with torch.random.fork_rng():
        for m, state in enumerate(data["actors"]):
            if "weights" not in state:
                algo = data.get("algo")
                raise ConfigError(key, f"{file}: actor {m} is not a quantum actor (algo {algo!r})")
            actor = QuantumActor(project.actor, env.obs_dim, N_ACTIONS)
            actor.load_state_dict(state)
            actors.append(actor)
    if len(actors) != project.env.world.n_uavs:
        raise ConfigError(key, f"{file}: {len(actors)} actors for {project.env.world.n_uavs} UAVs")
    seed = policy_file.source_of(data, kind).get("seed")
    if not isinstance(seed, int):
        raise ConfigError(key, f"{file}: names no run seed (source.seed / progress.seed)")
    return TrainedFleet(label=spec, path=str(file), seed=seed, env=env, actors=tuple(actors))


__all__ = ["TrainedFleet", "load_fleet"]
