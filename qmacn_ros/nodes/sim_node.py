"""``sim``: owns the environment and runs the fleet in lockstep (docs/fleet.md "Lockstep protocol").

The control logic is :class:`qmacn_ros.fleet.sim_loop.SimLoop` (pure, unit-tested with a fake clock);
this node feeds it moves, statuses and timer ticks and carries out the effects it returns: publish the
observations, the UAV and user states and markers, the experiences and the episode metrics, finish.
Each state's ``/clock`` and stamps are its simulated time, ``/tf`` its UAVs' poses (docs/fleet.md
"Simulated time", "Frames and TF"); the tick timer runs on the steady clock.
"""

from __future__ import annotations

import time
from functools import partial
from typing import Any

from qmacn_msgs.msg import Move, Observation
from rclpy.duration import Duration
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.fleet import auth, peers, sim_effects, sim_loop, sim_summary
from qmacn_ros.fleet import diagnostics as health
from qmacn_ros.fleet.freshness import STALE_STATUS, StatusOrder
from qmacn_ros.fleet.settings import SimSettings
from qmacn_ros.fleet.standard_views import StandardViews
from qmacn_ros.interface import topics
from qmacn_ros.interface.cdr import after_header
from qmacn_ros.interface.message_limits import MOVE_KEY, Sizes
from qmacn_ros.interface.profile import load_config, resolve_profile
from qmacn_ros.interface.sim_time import SimTime
from qmacn_ros.interface.status import AgentStatus, LearnerStatus, RecorderStatus
from qmacn_ros.nodes import admitted, convert, diagnostics
from qmacn_ros.nodes.clock import ClockPublisher, steady_timer, time_msg
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for
from qmacn_ros.nodes.markers import MarkerView, coverage_radius_m
from qmacn_ros.nodes.standard_views import StandardViewPublishers
from qmacn_ros.nodes.tf_view import TfView


class SimNode(FleetNode):
    """The simulator node; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim", **kwargs)
        s = self.settings = declare_settings(self, SimSettings, "sim")
        self.executor_kind = s.executor
        profile = resolve_profile(s.profile)
        self.loop = sim_loop.SimLoop.from_profile(profile, s)  # the env, its profile's training section
        self.env = self.loop.env
        n = self.env.n_uavs
        self.auth = auth.sim_auth(s.authenticate, s.key_dir, n, drops=self.drops,
                                  log=self.get_logger().warning)  # fleet/auth.py
        self.statuses = StatusOrder()
        self.coverage_m = coverage_radius_m(self.env.config)
        self.obs_pubs = [self.publisher(topics.OBSERVATION, m) for m in range(n)]
        self._obs_msgs = [Observation() for _ in range(n)]  # reused every step (observation_msg)
        # raw, within the profile's size limits and the senders' rates, before conversion (nodes/admitted.py)
        self.admission = admitted.admission(self, "sim")
        sizes = Sizes(n, self.env.obs_dim, self.env.state_dim, self.env.n_actions)
        for m in range(n):  # a move the lockstep would drop is dropped by its key, before its HMAC
            admitted.subscribe(self, self.admission, topics.MOVE, sizes, self._on_move, m,
                               screen=self._refused_move)
            admitted.subscribe(self, self.admission, topics.AGENT_STATUS, sizes,
                               partial(self._on_status, AgentStatus, m), m)
        admitted.subscribe(self, self.admission, topics.LEARNER_STATUS, sizes,
                           partial(self._on_status, LearnerStatus, -1))
        admitted.subscribe(self, self.admission, topics.RECORDER_STATUS, sizes,
                           partial(self._on_status, RecorderStatus, -1), reader=False)
        # the UavState writer holds 52 steps of every UAV at least (topics.UAV_STATES_STEPS)
        self.uav_pub = self.publisher(topics.UAV_STATES, n_uavs=self.env.n_uavs)
        self.users_pub, self.exp_pub, self.metrics_pub = (self.publisher(row) for row in (
            topics.USERS, topics.EXPERIENCE, topics.EPISODE_METRICS))
        self.marker_pub = self.publisher(topics.MARKERS) if s.publish_markers else None
        self.markers = MarkerView(self.marker_pub, self.coverage_m) if self.marker_pub else None
        self.standard = StandardViewPublishers(self, n, StandardViews(  # Odometry, NavSatFix, BatteryState...
            self.env.config, load_config(profile).geodetic_origin))
        self.sim_time = SimTime.of(self.env.config)  # every stamp is t(episode, step) (interface/sim_time.py)
        self.clock_pub = ClockPublisher(self.publisher(topics.CLOCK))
        self.tf = TfView(self.publisher(topics.TF), self.publisher(topics.TF_STATIC), n,  # nodes/tf_view.py
                         self.standard.views.origin)
        self.handlers.update({sim_effects.OpenStep: self._do_open, sim_effects.Views: self._do_views,
                              sim_effects.ExperienceOut: self._do_experience,
                              sim_effects.MetricsOut: self._do_metrics, sim_effects.Finish: self._do_finish})
        self.timer = steady_timer(self, self.loop.tick_period_s, self._on_tick)  # never on sim time
        self.diagnostics = diagnostics.attach(self, health.SimDiagnostics, "sim", health.judge_sim,
                                              self._health)  # /diagnostics on a steady timer
        self.get_logger().info(f"profile {profile}: {self.loop.describe()}")

    def _health(self, now: float) -> health.SimHealth:
        return health.sim_health(self.loop, now, self.drops.total, self.diagnostics.reporter.before,
                                 self.drops.as_dict())

    def peers(self) -> peers.Peers:
        """What the graph shows of the sim's topics, judged by :meth:`SimLoop.peers`."""
        uavs, count = range(self.env.n_uavs), self.count_publishers
        views = (self.uav_pub, self.users_pub, self.metrics_pub, self.marker_pub)
        return self.loop.peers(peers.PeerCounts(
            tuple(p.get_subscription_count() for p in self.obs_pubs), self.exp_pub.get_subscription_count(),
            tuple(p.get_subscription_count() for p in views if p), count(topics.ACTOR_PARAMETERS.name()),
            tuple(count(topics.MOVE.name(m)) for m in uavs),
            tuple(count(topics.AGENT_STATUS.name(m)) for m in uavs), count(topics.LEARNER_STATUS.name())))

    # ------------------------------------------------------------------ inputs
    def _on_tick(self) -> None:
        if self.loop.phase != sim_loop.DONE:
            self._guard(lambda now: self.loop.tick(now, self.peers() if self.loop.wants_peers else None))

    def _on_move(self, msg: Move) -> None:
        if self.auth.accept_move(msg) is None:
            return  # not from UAV m's agent, or of another run: dropped, counted, logged at a rate limit
        mv = self.parsed(f"move ({msg.episode}, {msg.step})",
                         lambda: convert.parse_move(msg, self.env.n_actions))
        if mv is None:
            return

        def offer(now: float) -> list:
            reason, effects = self.loop.on_move(now, mv.uav_id, mv.episode, mv.step, mv.action,
                                                mv.policy_version)
            if reason is not None:
                self.drop(reason, f"move of UAV {mv.uav_id} for ({mv.episode}, {mv.step})")
            return effects
        self._guard(offer)

    def _refused_move(self, data: bytes | memoryview) -> str | None:
        """Why the lockstep would drop this raw move now, whoever sent it (read from its key: episode, step,
        UAV, action, version); None: check it whole, authenticate it, offer it (docs/fleet.md "Bounded
        cost per message")."""
        try:
            episode, step, uav_id, action, version = after_header(data, MOVE_KEY)
        except ValueError:
            return None  # the admission's check says why
        return self.loop.lockstep.check(uav_id, episode, step, action, version)

    def _on_status(self, kind: type, uav_id: int, msg: UInt64MultiArray) -> None:
        data = self.auth.accept_status(kind.__name__, msg.data, uav_id)  # agents' and learner's are signed
        if data is None:
            return  # rejected: counted, logged at a rate limit
        status = self.parsed(kind.__name__, lambda: kind.decode(data))
        if status is None:
            return
        if not self.statuses.accepts((kind.__name__, uav_id), status.boot_id, status.progress()):
            self.drop(STALE_STATUS, f"{kind.__name__} {status.encode()} of UAV {uav_id}")
            return  # behind one taken before (a replay): statuses only move forward (fleet/freshness.py)
        self._guard(lambda now: self.loop.on_status(now, status, uav_id))

    def _guard(self, step) -> None:
        """Run one loop input and its effects; a failure there is a bug, not bad input: exit 1."""
        if self.finished:
            return
        try:
            self.carry_out(step(time.monotonic()))
        except Exception as exc:
            self.get_logger().error(f"simulation failed: {exc!r}")
            self.loop.phase = sim_loop.DONE
            self.finish(1)

    # ------------------------------------------------------------------ effects
    def _do_open(self, e: sim_effects.OpenStep) -> None:
        stamp = self._advance_clock(e.episode, e.step)
        for m, pub in enumerate(self.obs_pubs):
            pub.publish(self.auth.sign_observation(convert.observation_msg(
                stamp, e.episode, e.step, m, e.observations[m], e.alive[m], e.explore, e.epsilon,
                reuse=self._obs_msgs[m], env_digest=self.loop.env_digest)))

    def _do_views(self, e: sim_effects.Views) -> None:
        """UAV states, users, markers and the standard views; built only when someone subscribes."""
        stamp = self._advance_clock(e.episode, e.step)
        self.tf.publish(stamp, e.out.info)
        if self.uav_pub.get_subscription_count():
            for msg in convert.uav_states_of(stamp, e, self.env.battery_j):
                self.uav_pub.publish(msg)
        if self.users_pub.get_subscription_count():
            self.users_pub.publish(convert.users_of(stamp, e))
        if self.markers is not None:
            self.markers.publish(stamp, e.out.info)
        self.standard.publish(stamp, e)  # the standard messages (nodes/standard_views.py)

    def _advance_clock(self, episode: int, step: int) -> Any:
        """The stamp of state ``(episode, step)``; ``/clock`` moves on to it first."""
        ns = self.sim_time.ns(episode, step)
        self.clock_pub.advance(ns)
        return time_msg(ns)

    def _do_experience(self, e: sim_effects.ExperienceOut) -> None:
        stamp = time_msg(self.sim_time.ns(e.episode, e.step))  # the step the transition starts from
        self.exp_pub.publish(self.auth.sign_experience(convert.experience_msg(
            stamp, **vars(e), env_digest=self.loop.env_digest)))

    def _do_metrics(self, e: sim_effects.MetricsOut) -> None:
        stamp = time_msg(self.sim_time.ns(e.summary.episode, e.summary.steps))  # the episode's last state
        self.metrics_pub.publish(self.auth.sign_metrics(convert.metrics_msg(stamp, e.summary)))

    def _do_finish(self, e: sim_effects.Finish) -> None:
        self.diagnostics.publish()  # the last report says "done"
        for pub in (self.exp_pub, self.metrics_pub, self.diagnostics.publisher):  # reliable readers get all
            pub.wait_for_all_acked(Duration(seconds=2.0))
        self.get_logger().info(sim_summary.report(self.statistics(), self.settings.summary_path))
        if self.settings.shutdown_when_done:
            self.finish(e.code)

    def statistics(self) -> dict[str, Any]:
        """Run statistics and per-episode metrics (the summary file's content), with the node's drops."""
        return {**self.loop.statistics(time.monotonic(), self.drops, self.auth),
                "admission_rejections": self.admission.counts()}  # also in dropped_moves


def main(argv: list[str] | None = None) -> int:
    return main_for(SimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
