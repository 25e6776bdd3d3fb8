"""``sim``: owns the environment and runs the fleet in lockstep (docs/fleet.md "Lockstep protocol").

The control logic is :class:`qmacn_ros.fleet.sim_loop.SimLoop` (pure, unit-tested with a fake clock);
this node feeds it moves, statuses and timer ticks and carries out the effects it returns: publish the
observations, the UAV and user states and markers, the experiences and the episode metrics, finish.
"""

from __future__ import annotations

import time
from typing import Any

from qmacn_msgs.msg import EpisodeMetrics, Experience, Move, Observation, UavState, UserStates
from rclpy.duration import Duration
from std_msgs.msg import UInt64MultiArray
from visualization_msgs.msg import MarkerArray

from qmacn_ros.configuration import load_section
from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.fleet import auth, topics
from qmacn_ros.fleet.drops import MalformedError
from qmacn_ros.fleet.settings import MAX_STEPS_AHEAD, SimSettings
from qmacn_ros.fleet.sim_loop import (
    DONE,
    ExperienceOut,
    Finish,
    Log,
    MetricsOut,
    OpenStep,
    Peers,
    SimLoop,
    Views,
    done_line,
    write_summary,
)
from qmacn_ros.fleet.status import AgentStatus, LearnerStatus, RecorderStatus
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.nodes import convert, qos
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for, resolve_profile
from qmacn_ros.nodes.markers import coverage_radius_m, fleet_markers

MARKER_PERIOD_S = 0.1  # markers are for viewing: at most 10 per second


class SimNode(FleetNode):
    """The simulator node; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim", **kwargs)
        s = self.settings = declare_settings(self, SimSettings, "sim")
        self.executor_kind = s.executor
        profile = resolve_profile(s.profile)
        self.env_config = load_env_config(str(profile))
        self.training = load_section(profile, "training", TrainingConfig)
        self.env = MobileAccessEnv(self.env_config, batch_size=1, seed=s.seed)
        self.loop = SimLoop(self.env, self.training, s)
        n = self.env.n_uavs
        topics.check_steps_ahead(s.max_steps_ahead, n, MAX_STEPS_AHEAD)
        self.auth = auth.sim_auth(s.authenticate, s.key_dir, n, drops=self.drops,
                                  log=self.get_logger().warning)  # fleet/auth.py
        self.coverage_m = coverage_radius_m(self.env_config)
        self.obs_pubs = [self.create_publisher(Observation, qos.observation_topic(m), qos.observation_qos())
                         for m in range(n)]
        self._obs_msgs = [Observation() for _ in range(n)]  # reused every step (observation_msg)
        for m in range(n):
            self.create_subscription(Move, qos.move_topic(m), self._on_move, qos.reader_qos(qos.move_qos()))
            self.create_subscription(UInt64MultiArray, qos.agent_status_topic(m),
                                     lambda msg, m=m: self._on_status(AgentStatus, msg, m),
                                     qos.reader_qos(qos.status_qos()))
        self.create_subscription(UInt64MultiArray, qos.LEARNER_STATUS,
                                 lambda msg: self._on_status(LearnerStatus, msg),
                                 qos.reader_qos(qos.status_qos()))
        self.create_subscription(UInt64MultiArray, qos.RECORDER_STATUS,
                                 lambda msg: self._on_status(RecorderStatus, msg), qos.status_qos())
        self.uav_pub = self.create_publisher(UavState, qos.UAV_STATES, qos.uav_states_qos())
        self.users_pub = self.create_publisher(UserStates, qos.USERS, qos.users_qos())
        self.exp_pub = self.create_publisher(Experience, qos.EXPERIENCE, qos.experience_qos())
        self.metrics_pub = self.create_publisher(EpisodeMetrics, qos.EPISODE_METRICS,
                                                 qos.episode_metrics_qos())
        self.marker_pub = (self.create_publisher(MarkerArray, qos.MARKERS, qos.markers_qos())
                           if s.publish_markers else None)
        self._stamp = self.get_clock().now().to_msg()
        self._last_markers = -1.0
        self._handlers = {OpenStep: self._do_open, Views: self._do_views, ExperienceOut: self._do_experience,
                          MetricsOut: self._do_metrics, Log: self._do_log, Finish: self._do_finish}
        self.timer = self.create_timer(min(0.05, s.move_timeout_s / 4.0), self._on_tick)  # timeout resolution
        self.get_logger().info(
            f"profile {profile}: {n} UAVs, {self.env.n_users} users, {self.loop.steps_per_episode} steps per "
            f"episode, {s.training_episodes} training + {s.inference_episodes} inference episodes, move "
            f"timeout {s.move_timeout_s} s, sync {s.sync}")

    # what tests and tools read
    lockstep = property(lambda self: self.loop.lockstep)
    current = property(lambda self: self.loop.current)
    steps_done = property(lambda self: self.loop.stats.steps_done)
    summaries = property(lambda self: self.loop.summaries)

    def peers(self) -> Peers:
        """Every agent, the learner and the recorder (as configured) are matched on the sim's topics.

        An agent: a subscriber of its observation topic and a publisher of its move topic. The learner:
        the publisher of the actor parameters and a subscriber of the experiences (training only). The
        recorder: one more subscriber of every topic the sim publishes (and its own status, SimLoop).
        """
        s, n = self.settings, self.env.n_uavs
        rec = int(s.wait_for_recorder)
        learner = int(s.wait_for_learner and s.training_episodes > 0)
        wanted = [(p, 1 + rec) for p in self.obs_pubs] + [(self.exp_pub, learner + rec)]
        wanted += [(p, rec) for p in (self.uav_pub, self.users_pub, self.metrics_pub, self.marker_pub) if p]
        ready = ((not learner or self.count_publishers(qos.ACTOR_PARAMETERS) > 0)
                 and all(pub.get_subscription_count() >= k for pub, k in wanted)
                 and all(self.count_publishers(qos.move_topic(m)) > 0 for m in range(n)))
        return Peers(ready, tuple(self.count_publishers(qos.agent_status_topic(m)) > 0 for m in range(n)),
                     self.count_publishers(qos.LEARNER_STATUS) > 0)

    # ------------------------------------------------------------------ inputs
    def _on_tick(self) -> None:
        if self.loop.phase != DONE:
            self._guard(lambda now: self.loop.tick(now, self.peers() if self.loop.wants_peers else None))

    def _on_move(self, msg: Move) -> None:
        if not self.auth.accept_move(msg):
            return  # not from UAV m's agent: dropped, counted, logged at a rate limit
        try:
            mv = convert.parse_move(msg, self.env.n_actions)
        except MalformedError as exc:
            self.drop(exc.reason, f"move ({msg.episode}, {msg.step})")
            return
        reasons: list = []

        def offer(now: float) -> list:
            reason, effects = self.loop.on_move(now, mv.uav_id, mv.episode, mv.step, mv.action,
                                                mv.policy_version)
            reasons.append(reason)
            return effects
        self._guard(offer)
        if reasons and reasons[0] is not None:
            self.drop(reasons[0], f"move of UAV {mv.uav_id} for ({mv.episode}, {mv.step})")

    def _on_status(self, kind: type, msg: UInt64MultiArray, uav_id: int = -1) -> None:
        data = self.auth.accept_status(kind.__name__, msg.data, uav_id)  # agents' and learner's are signed
        if data is None:
            return  # rejected: counted, logged at a rate limit
        try:
            status = kind.decode(data)
        except MalformedError as exc:
            self.drop(exc.reason, kind.__name__)
            return
        if kind is AgentStatus:
            self._guard(lambda now: self.loop.on_agent_status(now, uav_id, status))
        elif kind is LearnerStatus:
            self._guard(lambda now: self.loop.on_learner_status(now, status))
        else:
            self._guard(lambda now: self.loop.on_recorder_status(now, status))

    def _guard(self, step) -> None:
        """Run one loop input and its effects; a failure there is a bug, not bad input: exit 1."""
        if self.finished:
            return
        try:
            for effect in step(time.monotonic()):
                self._handlers[type(effect)](effect)
        except Exception as exc:
            self.get_logger().error(f"simulation failed: {exc!r}")
            self.loop.phase = DONE
            self.finish(1)

    # ------------------------------------------------------------------ effects
    def _do_open(self, e: OpenStep) -> None:
        self._stamp = stamp = self.get_clock().now().to_msg()
        for m, pub in enumerate(self.obs_pubs):
            pub.publish(self.auth.sign_observation(convert.observation_msg(
                stamp, e.episode, e.step, m, e.observations[m], e.alive[m], e.explore, e.epsilon,
                reuse=self._obs_msgs[m])))

    def _do_views(self, e: Views) -> None:
        """UAV states, users and markers; built only when someone subscribes (they are for viewing)."""
        info, stamp = e.out.info, self._stamp
        if self.uav_pub.get_subscription_count():
            for msg in convert.uav_state_msgs(stamp, e.episode, e.step, info.uav_xy[0], info.gps_xy[0],
                                              info.altitude_m[0], info.energy_j[0], self.env.battery_j,
                                              info.alive[0]):
                self.uav_pub.publish(msg)
        if self.users_pub.get_subscription_count():
            self.users_pub.publish(convert.users_msg(
                stamp, e.episode, e.step, e.out.reward[0], info.overlap[0], info.user_xy[0],
                info.traffic_class[0], info.requested_rate_mbps[0], info.serving_uav[0], info.rate_mbps[0],
                info.shannon_mbps[0], info.sinr_db[0], info.qos[0]))
        now = time.monotonic()
        if (self.marker_pub is not None and now - self._last_markers >= MARKER_PERIOD_S
                and self.marker_pub.get_subscription_count()):
            self._last_markers = now
            self.marker_pub.publish(fleet_markers(stamp, info.uav_xy[0], info.altitude_m[0], info.alive[0],
                                                  info.user_xy[0], info.serving_uav[0], self.coverage_m))

    def _do_experience(self, e: ExperienceOut) -> None:
        self._stamp = self.get_clock().now().to_msg()
        self.exp_pub.publish(self.auth.sign_experience(convert.experience_msg(
            self._stamp, e.episode, e.step, e.state, e.observations, e.actions, e.reward, e.next_state,
            e.next_observations, e.done, e.terminal)))

    def _do_metrics(self, e: MetricsOut) -> None:
        self.metrics_pub.publish(convert.metrics_msg(self.get_clock().now().to_msg(), e.summary))

    def _do_log(self, e: Log) -> None:
        self.log(e)

    def _do_finish(self, e: Finish) -> None:
        for pub in (self.exp_pub, self.metrics_pub):  # let reliable readers have everything
            pub.wait_for_all_acked(Duration(seconds=2.0))
        stats = self.statistics()
        self.get_logger().info(done_line(stats))
        if self.settings.summary_path:
            write_summary(self.settings.summary_path, stats)
        if self.settings.shutdown_when_done:
            self.finish(e.code)

    def statistics(self) -> dict[str, Any]:
        """Run statistics and per-episode metrics (the summary file's content)."""
        stats = self.loop.statistics(time.monotonic())
        stats["dropped_moves"] = self.drops.as_dict()
        stats["authenticated"] = self.auth.enabled
        stats["auth_rejections"] = self.auth.counts()  # forged/unsigned moves (also in dropped_moves)
        return stats


def main(argv: list[str] | None = None) -> int:
    return main_for(SimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
