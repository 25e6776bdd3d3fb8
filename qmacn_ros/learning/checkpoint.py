"""Checkpoints: a torch.save'd dict loadable with ``torch.load(path, weights_only=True)``.

Layout (docs/architecture.md "Checkpoints")::

    {"format": 1, "algo": "qmacn"|"cmarl"|"random", "actors": [state_dict per UAV], "critic": state_dict,
     "optimizers": {"actors": [...], "critic": ...}, "learner": {"updates", "target_critic"},
     "architecture": {"actors": [str], "critic": str}, "config": <plain dict of the profile>,
     "rng": {...}, "progress": {...}, "buffer": <ReplayBuffer.state_dict()> (resume checkpoints only)}

Writes are atomic: a temporary file in the same folder, fsync'd, then renamed over the target.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch

from qmacn_ros.learning.ctde import CTDELearner
from qmacn_ros.learning.replay import ReplayBuffer

FORMAT = 1


def checkpoint_dict(algo: str, learner: CTDELearner | None, config: dict[str, Any],
                    progress: dict[str, Any], rng: dict[str, Any] | None = None,
                    buffer: ReplayBuffer | None = None) -> dict[str, Any]:
    """Assemble a checkpoint dict (``learner=None`` for the network-free random walk)."""
    body: dict[str, Any] = {"format": FORMAT, "algo": algo, "config": config, "progress": progress,
                            "rng": rng or {}}
    if learner is not None:
        body.update(learner.state_dict())
        body["architecture"] = {"actors": [learner.actor_architecture(m) for m in range(learner.n_agents)],
                                "critic": learner.critic.architecture()}
    else:
        body.update({"actors": [], "critic": {}, "optimizers": {}, "learner": {}, "architecture": {}})
    if buffer is not None:
        body["buffer"] = buffer.state_dict()
    return body


def save_checkpoint(path: str | Path, checkpoint: dict[str, Any]) -> Path:
    """Atomically write ``checkpoint`` (from :func:`checkpoint_dict`) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            torch.save(checkpoint, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Load a checkpoint with ``weights_only=True``; a missing, corrupt or foreign file is a ValueError."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"checkpoint not found: {path}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for truncated or unsafe files
        raise ValueError(f"{path} is not a loadable checkpoint: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{path}: not a qmacn_ros checkpoint of format {FORMAT}")
    for key in ("algo", "actors", "critic", "config", "progress"):
        if key not in data:
            raise ValueError(f"{path}: checkpoint lacks the key {key!r}")
    return data
