"""The learner's control loop, without ROS: ingest, train, publish, checkpoint, acknowledge.

:class:`LearnerLoop` holds the :class:`~qmacn_ros.learning.ctde.CTDELearner`, the replay buffer D, the
sampling RNG and the progress counters. :meth:`LearnerLoop.start` and :meth:`LearnerLoop.on_transition`
return the effects the node carries out: :class:`PublishParameters` (packets already packed, so each
version holds the values of its moment), :class:`PublishStatus` (the acknowledgement the sim's
episode-boundary sync waits for, :mod:`qmacn_ros.interface.status`) and :class:`~qmacn_ros.fleet.effects.Log`.
Checkpoints are written by the loop itself (a file, not ROS). Unit-tested in
``test/test_fleet_learner_loop.py``.

Cadence (Algorithm 1): every transition goes into D (no bootstrap from s' when ``terminated``, or when
``truncated`` and ``training.bootstrap_on_truncation`` is false); at the transition with ``terminated``
or ``truncated`` (the end of a training episode), once D holds ``learning_starts`` transitions,
``updates_per_episode`` update rounds, publishing all actors with the next version every
``publish_every_updates`` updates and checkpointing every ``checkpoint_every_updates`` (the state at
the end of the round, written after the status went out); then the status.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qmacn_ros.env.normalize import ObservationNormalizer, normalize_state
from qmacn_ros.fleet import packing
from qmacn_ros.fleet.drops import StepOrder
from qmacn_ros.fleet.effects import Log
from qmacn_ros.interface import parameters
from qmacn_ros.interface.profile import env_digest
from qmacn_ros.interface.status import LearnerStatus
from qmacn_ros.learning.checkpoint import checkpoint_dict, load_checkpoint, save_checkpoint
from qmacn_ros.schema import ConfigError
from qmacn_ros.seeding import learner_update_seed

__all__ = ["LearnerLoop", "Log", "PublishParameters", "PublishStatus", "SaveCheckpoint"]


@dataclass(frozen=True)
class PublishParameters:
    version: int
    packets: tuple[parameters.ParameterPacket, ...]  # one per actor


@dataclass(frozen=True)
class PublishStatus:
    status: LearnerStatus


@dataclass(frozen=True)
class SaveCheckpoint:
    """Write the checkpoint now (after the parameters and the status went out: off the sim's path)."""


class LearnerLoop:
    """See the module docstring. ``settings`` is a :class:`qmacn_ros.fleet.settings.LearnerSettings`."""

    def __init__(self, learner: Any, buffer: Any, training: Any, settings: Any, env_config: Any,
                 profile_dict: dict, boot_id: int, algo: str = "qmacn", run_id: int = 0) -> None:
        self.learner, self.buffer, self.training, self.s = learner, buffer, training, settings
        self.run_id = int(run_id)
        # the sim's (boot, episode, step) of the last experience taken (fleet/freshness.py); kept in the
        # checkpoint, so a learner resumed in the same run takes none of the run's experiences again
        self.order = StepOrder()
        self.env_config, self.profile_dict, self.boot_id, self.algo = env_config, profile_dict, boot_id, algo
        self.normalize_observations = ObservationNormalizer(env_config)
        self.env_digest = env_digest(env_config)  # in every parameter packet; experiences must match
        self.rng = np.random.default_rng(learner_update_seed(settings.seed))
        self.version = 0
        self.experiences = 0
        self.episodes = 0
        self.episodes_through = 0  # the last episode whose final experience was ingested + 1
        self.last_losses: dict[str, float] = {}
        self.dirty = False
        self._save_due = False
        path = settings.checkpoint_path
        self.checkpoint_path = Path(path).expanduser() if path else None

    # ------------------------------------------------------------------ checkpoints
    def resume_if_possible(self) -> list:
        """Resume from the checkpoint if configured and present; a bad or foreign file is a ConfigError."""
        path = self.checkpoint_path
        if path is None or not self.s.resume or not path.is_file():
            return []
        try:
            ckpt = load_checkpoint(path)
            if ckpt["algo"] != self.algo:
                raise ValueError(f"it is a {ckpt['algo']} checkpoint, this learner trains {self.algo}")
            self.learner.load_state_dict(ckpt)
            if "buffer" in ckpt:
                self.buffer.load_state_dict(ckpt["buffer"])
        except (ValueError, KeyError, RuntimeError) as exc:  # torch raises RuntimeError on shape mismatch
            raise ConfigError("learner.checkpoint_path", f"cannot resume from {path}: {exc}") from exc
        progress = ckpt["progress"]
        self.version = int(progress.get("version", 0))
        self.experiences = int(progress.get("experiences", 0))
        self.episodes = int(progress.get("episodes", 0))
        self.episodes_through = int(progress.get("episodes_through", 0))
        fresh = progress.get("freshness", {})
        if fresh.get("run_id") == self.run_id and fresh.get("last") is not None:
            self.order = StepOrder(tuple(int(k) for k in fresh["last"]))
        if "numpy" in ckpt.get("rng", {}):
            self.rng.bit_generator.state = ckpt["rng"]["numpy"]
        return [Log("info", f"resumed from {path}: {self.learner.updates} updates, parameters "
                            f"v{self.version}, {len(self.buffer)} transitions, episodes < "
                            f"{self.episodes_through} ingested")]

    def save(self) -> Path | None:
        """Write the resume checkpoint atomically (no-op without a checkpoint path)."""
        if self.checkpoint_path is None:
            return None
        progress = {"version": self.version, "updates": self.learner.updates, "experiences": self.experiences,
                    "episodes": self.episodes, "episodes_through": self.episodes_through,
                    "freshness": {"run_id": self.run_id,
                                  "last": list(self.order.last) if self.order.last is not None else None}}
        body = checkpoint_dict(self.algo, self.learner, self.profile_dict, progress,
                               rng={"numpy": self.rng.bit_generator.state}, buffer=self.buffer)
        save_checkpoint(self.checkpoint_path, body)
        self.dirty = False
        return self.checkpoint_path

    # ------------------------------------------------------------------ effects
    def status(self) -> PublishStatus:
        return PublishStatus(LearnerStatus(self.boot_id, self.episodes_through, self.version))

    def publish(self) -> PublishParameters:
        """Every actor's parameters with the next version (saved with the next checkpoint)."""
        self.version += 1
        self.dirty = True
        digest = self.env_digest
        return PublishParameters(self.version, tuple(packing.pack(actor, m, self.version, digest)
                                                      for m, actor in enumerate(self.learner.actors)))

    def start(self) -> list:
        """At start: (re)publish what it holds as the next version, then the status."""
        return [self.publish(), self.status()]

    def on_agent_version(self, version: int) -> list:
        """An agent runs ``version``. Newer than ours only after this learner restarted from an older
        checkpoint (or none): then republish what we hold past it, so that versions keep increasing and
        the agents take our parameters instead of ignoring them as old."""
        if version <= self.version:
            return []
        self.version = version
        return [Log("warning", f"an agent runs v{version}, newer than this learner's checkpoint: "
                               f"republishing as v{version + 1}"), self.publish(), self.status()]

    def on_transition(self, t: Any) -> list:
        """One validated, in-order transition (``qmacn_ros.nodes.convert.Transition``, raw units)."""
        if (t.episode, t.step) == (0, 0):
            self.episodes_through = 0  # a new run of the sim
        cfg = self.env_config
        no_bootstrap = t.terminated or (t.truncated and not self.training.bootstrap_on_truncation)
        self.buffer.add(normalize_state(t.state, cfg), self.normalize_observations(t.observations),
                        t.actions, np.float32(t.reward), normalize_state(t.next_state, cfg),
                        self.normalize_observations(t.next_observations), no_bootstrap)
        self.experiences += 1
        self.dirty = True
        if not (t.terminated or t.truncated):
            return []
        self.episodes += 1
        self.episodes_through = max(self.episodes_through, t.episode + 1)  # (in the checkpoints of train)
        fx = self.train(t.episode)
        fx.append(self.status())
        if self._save_due:
            self._save_due = False
            fx.append(SaveCheckpoint())
        return fx

    def train(self, episode: int) -> list:
        """Algorithm 1 lines 12-18 after an episode; publish and checkpoint on schedule."""
        if len(self.buffer) < self.training.learning_starts:
            self._save_due = self.checkpoint_path is not None  # the buffer so far (small): a restart keeps it
            return [Log("info", f"episode {episode}: buffer {len(self.buffer)} < learning_starts "
                                f"{self.training.learning_starts}, not training yet")]
        fx: list = []
        for _ in range(self.training.updates_per_episode):
            self.last_losses = self.learner.update_from(self.buffer, self.rng)
            if self.learner.updates % self.s.publish_every_updates == 0:
                fx.append(self.publish())
            if self.learner.updates % self.s.checkpoint_every_updates == 0:
                self._save_due = True  # written at the end of the round (SaveCheckpoint)
        losses = " ".join(f"{k}={v:.4g}" for k, v in self.last_losses.items())
        published = [e.version for e in fx if isinstance(e, PublishParameters)]
        tail = f", published v{published[-1]}" if published else ""
        fx.append(Log("info", f"episode {episode}: {self.learner.updates} updates, buffer "
                              f"{len(self.buffer)}, {losses}{tail}"))
        return fx
