"""``agent``: one UAV's decentralized actor (``-p uav_id:=M``, ``-p algo:=...``), see docs/fleet.md; with
``--uav-ids 0-3`` the actors of several UAVs in one process (docs/fleet.md "Agents per process").

Subscribes its own observation, answers it with a Move chosen by pi_theta_m (epsilon-greedy in
training mode, greedy in inference mode) and the policy version used. Actor parameters arrive on a
TRANSIENT_LOCAL topic (a late or restarted agent gets the latest at once); a valid packet, of whatever
architecture the profile builds, is staged and swapped in before the next observation is answered, a bad
one is dropped and counted (qmacn_ros/fleet/policy.py AgentPolicy).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch
from qmacn_msgs.msg import ActorParameters, Move, Observation
from rclpy.parameter import Parameter
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.env.mobile_access import N_ACTIONS
from qmacn_ros.env.normalize import ObservationNormalizer
from qmacn_ros.fleet import auth
from qmacn_ros.fleet import diagnostics as health
from qmacn_ros.fleet.drops import StepOrder
from qmacn_ros.fleet.policy import AgentPolicy, choose
from qmacn_ros.fleet.settings import AgentSettings
from qmacn_ros.interface import topics
from qmacn_ros.interface.malformed import MalformedError
from qmacn_ros.interface.message_limits import Sizes
from qmacn_ros.interface.profile import env_digest, load_config, resolve_profile
from qmacn_ros.interface.status import AgentStatus, new_boot_id
from qmacn_ros.nodes import admitted, convert, diagnostics
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for
from qmacn_ros.nodes.container import hosted_uav_ids, main_hosting
from qmacn_ros.schema import ConfigError
from qmacn_ros.seeding import agent_action_seed


class AgentNode(FleetNode):
    """The agent of one UAV; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("agent", **kwargs)
        self.settings = declare_settings(self, AgentSettings, "agent")
        self.executor_kind = self.settings.executor
        project = load_config(resolve_profile(self.settings.profile))
        self.env_config = project.env
        n_uavs = self.env_config.world.n_uavs
        self.uav_id = self.settings.uav_id
        if self.uav_id >= n_uavs:
            raise ConfigError("agent.uav_id", f"must be < the profile's {n_uavs} UAVs, got {self.uav_id}")
        torch.set_num_threads(self.settings.torch_threads)
        self.selection = project.training.action_selection
        self.obs_dim, self.digest = self.env_config.obs_dim, env_digest(self.env_config)  # the sim's
        self.normalize = ObservationNormalizer(self.env_config)
        # The learner builds its actors with the same algorithm and seed: version 0 is the same on both sides.
        self.policy = AgentPolicy(project, self.settings.algo, self.settings.seed, self.uav_id,
                                  drops=self.drops, log=self.get_logger().warning,  # counts, logs drops
                                  shots=self.settings.shots)
        self.rng = np.random.default_rng(agent_action_seed(self.settings.seed, self.uav_id))
        self.boot_id = new_boot_id()
        self.auth = auth.agent_auth(self.settings.authenticate, self.settings.key_dir, self.uav_id,
                                    drops=self.drops, log=self.get_logger().warning,  # fleet/auth.py
                                    boot_id=self.boot_id)
        self.answered = 0
        self.order = StepOrder()  # the sim's (boot, episode, step): each observation answered once
        self._move = Move()  # reused for every answer (convert.move_msg overwrites all its fields)

        self.move_pub = self.publisher(topics.MOVE, self.uav_id)
        self._readers_awaited = False  # the first move waits for its readers (_await_move_readers)
        # raw, within the profile's and its actor's sizes and the senders' rates (nodes/admitted.py)
        self.admission = admitted.admission(self, "agent")
        sizes = Sizes(n_uavs, self.obs_dim, self.env_config.state_dim, N_ACTIONS, self.policy.layout)
        admitted.subscribe(self, self.admission, topics.OBSERVATION, sizes, self._on_observation, self.uav_id)
        admitted.subscribe(self, self.admission, topics.ACTOR_PARAMETERS, sizes, self._on_parameters)
        # which version the next answer uses, for the sim's episode-boundary sync (interface/status.py)
        self.status_pub = self.publisher(topics.AGENT_STATUS, self.uav_id)
        self._publish_status()
        self.latency = health.LatencyWindow()  # observation in -> move out, for /diagnostics
        self.diagnostics = diagnostics.attach(self, health.AgentDiagnostics, "agent", health.judge_agent,
                                              self._health)
        self.get_logger().info(f"agent of UAV {self.uav_id} ({self.settings.algo}): "
                               f"{self.policy.architecture}, {self.policy.layout.size} parameters, "
                               f"selection {self.selection}, "
                               f"{self.policy.shots_text}")

    actor = property(lambda self: self.policy.actor)
    version = property(lambda self: self.policy.version)
    newest_version = property(lambda self: self.policy.newest_version)  # staged or in use

    def _publish_status(self) -> None:
        status = AgentStatus(self.boot_id, self.newest_version)
        self.status_pub.publish(UInt64MultiArray(data=self.auth.sign_status(status.encode())))  # signed

    def _on_parameters(self, msg: ActorParameters) -> None:
        if msg.uav_id != self.uav_id:
            return  # the packet of another UAV's actor: not ours, not an error
        if self.auth.accept_parameters(msg) is None:
            return  # not signed by the fleet's learner for this run: dropped, counted, logged at a rate limit
        try:
            packet = convert.parse_parameters(msg, self.digest)  # a learner of another profile: dropped
        except MalformedError as exc:
            self.drop(exc.reason, f"parameters v{msg.version}", exc)
            return
        if self.policy.offer(packet):  # staged: swapped in between steps, before the next answer
            self._publish_status()

    def _swap(self) -> None:
        line = self.policy.swap()
        if line is not None:
            self.get_logger().info(line)

    def _health(self, now: float) -> health.AgentHealth:
        return health.AgentHealth(now, self.uav_id, self.version, self.newest_version, self.answered,
                                  *self.latency.take(), self.drops.as_dict())

    def _stamp(self, observation: Observation) -> Any:
        """A move's stamp: on simulated time its observation's (the state's time), else the wall clock's."""
        clock = self.get_clock()
        return observation.header.stamp if clock.ros_time_is_active else clock.now().to_msg()

    def _await_move_readers(self) -> None:
        """Before this boot's first move: wait (at most ``move_readers_wait_s``) until the move publisher
        has matched ``move_readers`` readers. At the fleet's start the sim has already waited for them; a
        restarted agent answers at once, and its first moves would otherwise reach the sim before the
        recorder has discovered the new publisher (lost from the bag: a volatile topic keeps nothing for a
        late reader)."""
        if self._readers_awaited:
            return
        self._readers_awaited = True
        want, deadline = self.settings.move_readers, time.monotonic() + self.settings.move_readers_wait_s
        while self.move_pub.get_subscription_count() < want and time.monotonic() < deadline:
            time.sleep(0.005)  # discovery runs in the middleware's threads
        have = self.move_pub.get_subscription_count()
        if have < want:
            self.get_logger().warning(f"first move sent to {have} of the {want} move readers expected "
                                      f"(waited {self.settings.move_readers_wait_s} s)")

    def _on_observation(self, msg: Observation) -> None:
        received = time.perf_counter()
        sim_boot = self.auth.accept_observation(msg)
        if sim_boot is None:
            return  # not from the sim, or of another run
        try:
            raw = convert.parse_observation(msg, self.uav_id, self.obs_dim, self.digest)
        except MalformedError as exc:
            self.drop(exc.reason, f"observation ({msg.episode}, {msg.step})", exc)
            return
        key = (sim_boot, int(msg.episode), int(msg.step))
        if self.stale(self.order, key, "observation"):  # a replay of this run's
            return
        if not msg.alive:
            self.order.accept(key)
            return  # a dead UAV does not move
        self._swap()
        x = self.normalize(raw)
        epsilon = float(msg.epsilon) if msg.explore else 0.0
        choice = choose(self.actor, x, epsilon, self.rng, self.selection)
        self._await_move_readers()
        self.move_pub.publish(self.auth.sign_move(convert.move_msg(
            self._stamp(msg), msg.episode, msg.step, self.uav_id, choice.action, self.version,
            choice.probabilities, choice.explored, reuse=self._move)))
        self.order.accept(key)
        self.answered += 1
        self.latency.add(time.perf_counter() - received)


def main(argv: list[str] | None = None) -> int:
    """One UAV's agent (``-p uav_id:=M``), or with ``--uav-ids 0-3`` (before ``--ros-args``) the agents of
    several UAVs in this process, each a node in /fleet/uav_<m> on one executor (nodes/container.py)."""
    ids = hosted_uav_ids(argv)
    if ids is None:
        return main_for(AgentNode, argv)
    return main_hosting(lambda m: AgentNode(namespace=f"/fleet/uav_{m}",
                                            parameter_overrides=[Parameter("uav_id", value=m)]), ids, argv)


if __name__ == "__main__":
    raise SystemExit(main())
