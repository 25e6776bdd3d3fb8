"""``learner``: replay buffer, centralized critic, CTDE training, versioned actor parameters.

The networks are those of the ``algo`` parameter (any algorithm of
``qmacn_ros.learning.algorithms.ALGORITHMS``, built there as the offline trainer builds them).

Every Experience from the sim (validated, normalised like the offline trainer does) goes into the
replay buffer D. At the end of each training episode (the experience with ``terminated`` or
``truncated``), once D holds ``learning_starts`` transitions, it runs ``updates_per_episode`` update rounds of
:class:`qmacn_ros.learning.CTDELearner` (Algorithm 1 lines 12-18), publishes all actors' parameters
with a new version every K updates, and checkpoints atomically every ``checkpoint_every_updates``
updates and on shutdown. On start it resumes from its checkpoint if there is one and (re)publishes
the parameters it holds with the next version, so versions keep increasing across restarts.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any

import torch
from qmacn_msgs.msg import Experience
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.env.mobile_access import N_ACTIONS
from qmacn_ros.fleet import auth
from qmacn_ros.fleet import diagnostics as health
from qmacn_ros.fleet.freshness import STALE_STATUS, StatusOrder
from qmacn_ros.fleet.learner_loop import LearnerLoop, PublishParameters, PublishStatus, SaveCheckpoint
from qmacn_ros.fleet.settings import LearnerSettings
from qmacn_ros.interface import policy_file, topics
from qmacn_ros.interface.malformed import MalformedError
from qmacn_ros.interface.message_limits import Sizes
from qmacn_ros.interface.profile import load_config, resolve_profile
from qmacn_ros.interface.status import AgentStatus, new_boot_id
from qmacn_ros.learning.algorithms import NetworkSizes, build_networks
from qmacn_ros.learning.ctde import CTDELearner
from qmacn_ros.learning.replay import ReplayBuffer
from qmacn_ros.learning.replay_memory import capacity_for_run
from qmacn_ros.nodes import admitted, convert, diagnostics
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for
from qmacn_ros.schema import load_yaml, replace


class LearnerNode(FleetNode):
    """The learner; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("learner", **kwargs)
        s = self.settings = declare_settings(self, LearnerSettings, "learner")
        self.executor_kind = s.executor
        profile = resolve_profile(s.profile)
        self.profile_dict = load_yaml(profile)
        project = load_config(profile)
        self.env_config, training = project.env, project.training
        overrides = {k: getattr(s, k) for k in ("learning_starts", "updates_per_episode") if getattr(s, k)}
        if "learning_starts" in overrides:
            overrides["learning_starts"] = max(overrides["learning_starts"], training.batch_size)
        self.training = replace(training, "training", **overrides) if overrides else training
        torch.set_num_threads(s.torch_threads)
        e = self.env_config
        self.n_uavs, self.obs_dim, self.state_dim = e.world.n_uavs, e.obs_dim, e.state_dim
        sizes = NetworkSizes(self.n_uavs, self.obs_dim, self.state_dim, N_ACTIONS)
        actors, critic = build_networks(s.algo, project.actor, project.critic, training, sizes, s.seed)
        policy = (policy_file.load_into(s.policy_file, actors, profile, algo=s.algo)  # before v1
                  if s.policy_file else None)
        self.training = self.training.resolved(self.env_config, project.critic.beta)  # reward_scale: auto
        self.learner = CTDELearner(actors, critic, self.training)
        capacity = capacity_for_run(self.training.buffer_capacity, s.training_episodes,
                                    self.env_config.steps_per_episode)  # what this run can fill
        self.buffer = ReplayBuffer(capacity, self.state_dim, self.n_uavs, self.obs_dim,
                                   seed=s.seed, n_actions=N_ACTIONS)
        self.boot_id = new_boot_id()
        self.auth = auth.learner_auth(s.authenticate, s.key_dir, self.n_uavs, drops=self.drops,
                                      log=self.get_logger().warning, boot_id=self.boot_id)  # fleet/auth.py
        self.loop = LearnerLoop(self.learner, self.buffer, self.training, s, self.env_config,
                                self.profile_dict, self.boot_id, s.algo, run_id=self.auth.run_id)
        self.statuses = StatusOrder()  # per agent: statuses only move forward (fleet/freshness.py)
        resumed = self.loop.resume_if_possible()  # this run's checkpoint: its experience order too

        self.param_pub = self.publisher(topics.ACTOR_PARAMETERS, n_uavs=self.n_uavs)
        self.status_pub = self.publisher(topics.LEARNER_STATUS)
        # raw, within the profile's sizes and the senders' rates, before conversion (nodes/admitted.py)
        self.admission = admitted.admission(self, "learner")
        sizes = Sizes(self.n_uavs, self.obs_dim, self.state_dim, N_ACTIONS)
        admitted.subscribe(self, self.admission, topics.EXPERIENCE, sizes, self._on_experience)
        for m in range(self.n_uavs):  # versions go on increasing after a restart (on_agent_version)
            admitted.subscribe(self, self.admission, topics.AGENT_STATUS, sizes,
                               partial(self._on_agent_status, m), m)
        self.handlers.update({PublishParameters: self._do_parameters, PublishStatus: self._do_status,
                              SaveCheckpoint: lambda e: self.loop.save()})
        self.carry_out(resumed + self.loop.start())
        self.diagnostics = diagnostics.attach(self, health.LearnerDiagnostics, "learner",
                                              health.judge_learner, self._health)
        self.get_logger().info(
            f"learner ({s.algo}): {self.n_uavs} actors ({actors[0].architecture()}), critic "
            f"({critic.architecture()}), buffer {len(self.buffer)}/{self.buffer.capacity}, "
            f"learning starts at {self.training.learning_starts}, "
            f"{self.training.updates_per_episode} update(s) per episode, "
            f"publishing every {s.publish_every_updates}, {self.learner.updates} updates so far")
        if policy is not None:  # interface/policy_file.py; a resume checkpoint's actors win over the file
            self.get_logger().info(f"policy_file: {policy.describe()}"
                                   + (" (superseded by the resume checkpoint)" if resumed else ""))
            for warning in policy.warnings:
                self.get_logger().warning(f"policy_file: {warning}")

    version = property(lambda self: self.loop.version)
    experiences = property(lambda self: self.loop.experiences)

    def _health(self, now: float) -> health.LearnerHealth:
        loop = self.loop
        return health.LearnerHealth(now, loop.version, self.learner.updates, loop.experiences, loop.episodes,
                                    len(self.buffer), self.buffer.capacity, self.training.learning_starts,
                                    dict(loop.last_losses), self.drops.as_dict())

    def save(self) -> Path | None:
        return self.loop.save()

    def close(self) -> None:
        if self.loop.dirty:
            try:
                self.loop.save()
                self.log_late(f"checkpoint written to {self.loop.checkpoint_path}")
            except Exception as exc:  # never lose the shutdown over a full disk; say so
                self.log_late(f"could not write the checkpoint: {exc!r}", error=True)

    def _do_parameters(self, e: PublishParameters) -> None:
        stamp = self.get_clock().now().to_msg()
        for packet in e.packets:
            self.param_pub.publish(self.auth.sign_parameters(convert.parameters_msg(stamp, packet)))

    def _do_status(self, e: PublishStatus) -> None:
        self.status_pub.publish(UInt64MultiArray(data=self.auth.sign_status(e.status.encode())))

    def _on_agent_status(self, uav_id: int, msg: UInt64MultiArray) -> None:
        data = self.auth.accept_agent_status(msg.data, uav_id)  # signed by agent m (fleet/auth.py)
        if data is None:
            return
        try:
            status = AgentStatus.decode(data)
        except MalformedError as exc:
            self.drop(exc.reason, "agent status")
            return
        if not self.statuses.accepts(uav_id, status.boot_id, status.progress()):
            self.drop(STALE_STATUS, f"agent status v{status.version} (boot {status.boot_id})")
            return
        self.carry_out(self.loop.on_agent_version(status.version))

    def _on_experience(self, msg: Experience) -> None:
        sim_boot = self.auth.accept_experience(msg)
        if sim_boot is None:
            return  # not signed by the sim for this run: dropped, counted, logged at a rate limit
        try:
            t = convert.parse_experience(msg, self.n_uavs, self.obs_dim, self.state_dim, N_ACTIONS,
                                         self.loop.env_digest)  # from a sim of another profile: dropped
        except MalformedError as exc:
            self.drop(exc.reason, f"experience ({msg.episode}, {msg.step})", exc)
            return
        key = (sim_boot, t.episode, t.step)
        if self.stale(self.loop.order, key, "experience"):  # a replay of this run's
            return
        self.loop.order.accept(key)
        self.carry_out(self.loop.on_transition(t))


def main(argv: list[str] | None = None) -> int:
    return main_for(LearnerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
