"""``learner``: replay buffer, quantum centralized critic, CTDE training, versioned actor parameters.

Every Experience from the sim (validated, normalised like the offline trainer does) goes into the
replay buffer D. At the end of each training episode (the experience with ``done``), once D holds
``learning_starts`` transitions, it runs ``updates_per_episode`` update rounds of
:class:`qmacn_ros.learning.CTDELearner` (Algorithm 1 lines 12-18), publishes all actors' parameters
with a new version every K updates, and checkpoints atomically every ``checkpoint_every_updates``
updates and on shutdown. On start it resumes from its checkpoint if there is one and (re)publishes
the parameters it holds with the next version, so versions keep increasing across restarts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from qmacn_msgs.msg import ActorParameters, Experience

from qmacn_ros.configuration import ConfigError, load_section, load_yaml, replace
from qmacn_ros.env import load_env_config
from qmacn_ros.env.mobile_access import N_ACTIONS
from qmacn_ros.env.normalize import ObservationNormalizer, normalize_state
from qmacn_ros.fleet import auth, parameters
from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.networks import build_actor, build_critic
from qmacn_ros.fleet.settings import LearnerSettings
from qmacn_ros.learning.checkpoint import checkpoint_dict, load_checkpoint, save_checkpoint
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.learning.ctde import CTDELearner
from qmacn_ros.learning.replay import ReplayBuffer
from qmacn_ros.nodes import convert, qos
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for, resolve_profile
from qmacn_ros.quantum import QNNConfig

STALE_STEP = "stale_step"


class LearnerNode(FleetNode):
    """The learner; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("learner", **kwargs)
        s = self.settings = declare_settings(self, LearnerSettings, "learner")
        self.executor_kind = s.executor
        profile = resolve_profile(s.profile)
        self.profile_dict = load_yaml(profile)
        self.env_config = load_env_config(str(profile))
        self.normalize_observations = ObservationNormalizer(self.env_config)
        training = load_section(profile, "training", TrainingConfig)
        overrides = {k: getattr(s, k) for k in ("learning_starts", "updates_per_episode") if getattr(s, k)}
        if "learning_starts" in overrides:
            overrides["learning_starts"] = max(overrides["learning_starts"], training.batch_size)
        self.training = replace(training, "training", **overrides) if overrides else training
        torch.set_num_threads(s.torch_threads)
        w = self.env_config.world
        self.n_uavs, self.obs_dim, self.state_dim = w.n_uavs, 2 + w.n_uavs + 1, 2 * w.n_uavs * w.n_users
        actor_cfg = load_section(profile, "actor", QNNConfig)
        critic_cfg = load_section(profile, "critic", QNNConfig)
        actors = [build_actor(actor_cfg, self.obs_dim, N_ACTIONS, s.seed, m) for m in range(self.n_uavs)]
        critic = build_critic(critic_cfg, self.state_dim, s.seed, self.n_uavs)
        self.learner = CTDELearner(actors, critic, self.training)
        self.buffer = ReplayBuffer(self.training.buffer_capacity, self.state_dim, self.n_uavs, self.obs_dim,
                                   seed=s.seed, n_actions=N_ACTIONS)
        self.rng = np.random.default_rng(s.seed)
        self.drops = DropCounter()
        self.auth = auth.learner_auth(s.authenticate, s.key_dir, drops=self.drops,
                                      log=self.get_logger().warning)  # fleet/auth.py
        self.version = 0
        self.experiences = 0
        self.episodes = 0
        self.last_key: tuple[int, int] | None = None
        self.last_losses: dict[str, float] = {}
        self._dirty = False
        self.checkpoint_path = Path(s.checkpoint_path).expanduser() if s.checkpoint_path else None
        if self.checkpoint_path is not None and s.resume and self.checkpoint_path.is_file():
            self._resume(self.checkpoint_path)

        self.param_pub = self.create_publisher(ActorParameters, qos.ACTOR_PARAMETERS,
                                               qos.actor_parameters_qos(self.n_uavs))
        self.create_subscription(Experience, qos.EXPERIENCE, self._on_experience, qos.experience_qos())
        self.publish_parameters()
        self.get_logger().info(
            f"learner: {self.n_uavs} actors ({actors[0].architecture()}), critic "
            f"({critic.architecture()}), buffer {len(self.buffer)}/{self.buffer.capacity}, "
            f"learning starts at {self.training.learning_starts}, "
            f"{self.training.updates_per_episode} update(s) per episode, "
            f"publishing every {s.publish_every_updates}, {self.learner.updates} updates so far")

    # ------------------------------------------------------------------ checkpoints
    def _resume(self, path: Path) -> None:
        """Load networks, optimizers, buffer, RNG and progress; a bad or foreign file is a ConfigError."""
        try:
            ckpt = load_checkpoint(path)
            self.learner.load_state_dict(ckpt)
            if "buffer" in ckpt:
                self.buffer.load_state_dict(ckpt["buffer"])
        except (ValueError, KeyError, RuntimeError) as exc:  # torch raises RuntimeError on shape mismatch
            raise ConfigError("learner.checkpoint_path", f"cannot resume from {path}: {exc}") from exc
        progress = ckpt["progress"]
        self.version = int(progress.get("version", 0))
        self.experiences = int(progress.get("experiences", 0))
        self.episodes = int(progress.get("episodes", 0))
        if "numpy" in ckpt.get("rng", {}):
            self.rng.bit_generator.state = ckpt["rng"]["numpy"]
        self.get_logger().info(f"resumed from {path}: {self.learner.updates} updates, parameters "
                               f"v{self.version}, {len(self.buffer)} transitions")

    def save(self) -> Path | None:
        """Write the resume checkpoint atomically (no-op without a checkpoint path)."""
        if self.checkpoint_path is None:
            return None
        progress = {"version": self.version, "updates": self.learner.updates, "experiences": self.experiences,
                    "episodes": self.episodes}
        body = checkpoint_dict("qmacn", self.learner, self.profile_dict, progress,
                               rng={"numpy": self.rng.bit_generator.state}, buffer=self.buffer)
        save_checkpoint(self.checkpoint_path, body)
        self._dirty = False
        return self.checkpoint_path

    def close(self) -> None:
        if self._dirty:
            try:
                self.save()
                self.log_late(f"checkpoint written to {self.checkpoint_path}")
            except Exception as exc:  # never lose the shutdown over a full disk; say so
                self.log_late(f"could not write the checkpoint: {exc!r}", error=True)

    # ------------------------------------------------------------------ parameters
    def publish_parameters(self) -> None:
        """Publish every actor's parameters with the next version (saved with the next checkpoint)."""
        self.version += 1
        self._dirty = True
        stamp = self.get_clock().now().to_msg()
        for m, actor in enumerate(self.learner.actors):
            self.param_pub.publish(self.auth.sign_parameters(
                convert.parameters_msg(stamp, parameters.pack(actor, m, self.version))))

    # ------------------------------------------------------------------ experiences
    def _drop(self, reason: str, what: str) -> None:
        n = self.drops.add(reason)
        self.get_logger().warning(f"dropped {what}: {reason} ({n} so far)", throttle_duration_sec=1.0)

    def _on_experience(self, msg: Experience) -> None:
        if not self.auth.accept_experience(msg):
            return  # not signed by the sim: dropped, counted, logged at a rate limit
        try:
            t = convert.parse_experience(msg, self.n_uavs, self.obs_dim, self.state_dim, N_ACTIONS)
        except convert.MalformedError as exc:
            self._drop(exc.reason, f"experience ({msg.episode}, {msg.step})")
            return
        key = (t.episode, t.step)
        if self.last_key is not None and key <= self.last_key and key != (0, 0):  # (0, 0): a new run
            self._drop(STALE_STEP, f"experience {key} (last {self.last_key})")
            return
        cfg = self.env_config
        # as the offline rollout: no bootstrap from s' at a terminal state, nor at the time limit
        # unless training.bootstrap_on_truncation
        no_bootstrap = t.terminal or (t.done and not self.training.bootstrap_on_truncation)
        self.buffer.add(normalize_state(t.state, cfg), self.normalize_observations(t.observations),
                        t.actions, np.float32(t.reward), normalize_state(t.next_state, cfg),
                        self.normalize_observations(t.next_observations), no_bootstrap)
        self.last_key = key
        self.experiences += 1
        self._dirty = True
        if t.done:
            self.episodes += 1
            self._train(t.episode)

    def _train(self, episode: int) -> None:
        """Algorithm 1 lines 12-18 after an episode; publish and checkpoint on schedule."""
        s = self.settings
        if len(self.buffer) < self.training.learning_starts:
            self.get_logger().info(f"episode {episode}: buffer {len(self.buffer)} < learning_starts "
                                   f"{self.training.learning_starts}, not training yet")
            return
        published = False
        for _ in range(self.training.updates_per_episode):
            self.last_losses = self.learner.update_from(self.buffer, self.rng)
            if self.learner.updates % s.publish_every_updates == 0:
                self.publish_parameters()
                published = True
            if self.learner.updates % s.checkpoint_every_updates == 0:
                self.save()
        losses = " ".join(f"{k}={v:.4g}" for k, v in self.last_losses.items())
        self.get_logger().info(f"episode {episode}: {self.learner.updates} updates, "
                               f"buffer {len(self.buffer)}, {losses}"
                               + (f", published v{self.version}" if published else ""))


def main(argv: list[str] | None = None) -> int:
    return main_for(LearnerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
