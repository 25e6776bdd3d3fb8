"""``sim``: owns the environment and runs the fleet in lockstep (docs/fleet.md "Lockstep protocol").

Each step: publish every UAV's observation (then the UAV and user states, markers), wait for the moves
of all live agents or the move timeout (missing moves hover, logged and counted), step the environment,
publish the joint experience (training mode) and, at episode end, the episode metrics.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from qmacn_msgs.msg import EpisodeMetrics, Experience, Move, Observation, UavState, UserStates
from rclpy.duration import Duration
from visualization_msgs.msg import MarkerArray

from qmacn_ros.configuration import load_section
from qmacn_ros.env import MobileAccessEnv, StepOutput, load_env_config
from qmacn_ros.fleet import auth
from qmacn_ros.fleet.drops import DropCounter, MalformedError
from qmacn_ros.fleet.lockstep import Lockstep
from qmacn_ros.fleet.metrics import EpisodeAccumulator, EpisodeSummary
from qmacn_ros.fleet.schedule import INFERENCE, TRAINING, episode_seed, mode_of
from qmacn_ros.fleet.settings import SimSettings
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.nodes import convert, qos
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for, resolve_profile
from qmacn_ros.nodes.markers import coverage_radius_m, fleet_markers

MARKER_PERIOD_S = 0.1  # markers are for viewing: at most 10 per second


class SimNode(FleetNode):
    """The simulator node; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim", **kwargs)
        self.settings = declare_settings(self, SimSettings, "sim")
        self.executor_kind = self.settings.executor
        profile = resolve_profile(self.settings.profile)
        self.env_config = load_env_config(str(profile))
        self.training = load_section(profile, "training", TrainingConfig)
        self.env = MobileAccessEnv(self.env_config, batch_size=1, seed=self.settings.seed)
        env = self.env
        self.steps_per_episode = (min(self.settings.max_steps_per_episode, env.steps_per_episode)
                                  if self.settings.max_steps_per_episode else env.steps_per_episode)
        self.total_episodes = self.settings.training_episodes + self.settings.inference_episodes
        self.lockstep = Lockstep(env.n_uavs, env.n_actions, self.settings.move_timeout_s)
        self.drops = DropCounter()
        self.auth = auth.sim_auth(self.settings.authenticate, self.settings.key_dir, env.n_uavs,
                                  drops=self.drops, log=self.get_logger().warning)  # fleet/auth.py
        self.accumulator = EpisodeAccumulator(env.n_uavs)
        self.coverage_m = coverage_radius_m(self.env_config)
        self.summaries: list[EpisodeSummary] = []
        self.latencies: list[float] = []
        self.steps_done = 0
        self.newest_version = 0

        self.obs_pubs = [self.create_publisher(Observation, qos.observation_topic(m), qos.observation_qos())
                         for m in range(env.n_uavs)]
        self._obs_msgs = [Observation() for _ in range(env.n_uavs)]  # reused every step (observation_msg)
        self.move_subs = [self.create_subscription(Move, qos.move_topic(m), self._on_move, qos.move_qos())
                          for m in range(env.n_uavs)]
        self.uav_pub = self.create_publisher(UavState, qos.UAV_STATES, qos.uav_states_qos())
        self.users_pub = self.create_publisher(UserStates, qos.USERS, qos.users_qos())
        self.exp_pub = self.create_publisher(Experience, qos.EXPERIENCE, qos.experience_qos())
        self.metrics_pub = self.create_publisher(EpisodeMetrics, qos.EPISODE_METRICS,
                                                 qos.episode_metrics_qos())
        self.marker_pub = (self.create_publisher(MarkerArray, qos.MARKERS, qos.markers_qos())
                           if self.settings.publish_markers else None)

        self.phase = "waiting"  # waiting -> running -> done
        self.episode = 0
        self.step_index = 0
        self.current: StepOutput | None = None
        self._created = time.monotonic()
        self._ready_since: float | None = None
        self._next_open_at = 0.0
        self._last_markers = -1.0
        self._run_started = 0.0
        self._run_wall = 0.0
        tick = min(0.05, self.settings.move_timeout_s / 4.0)  # timeout resolution; moves do not wait for it
        self.timer = self.create_timer(tick, self._on_tick)
        self.get_logger().info(
            f"profile {profile}: {env.n_uavs} UAVs, {env.n_users} users, {self.steps_per_episode} steps per "
            f"episode, {self.settings.training_episodes} training + {self.settings.inference_episodes} "
            f"inference episodes, move timeout {self.settings.move_timeout_s} s"
        )

    # ------------------------------------------------------------------ readiness
    def peers_ready(self) -> bool:
        """Every agent, the learner and the recorder (as configured) are matched on every topic.

        An agent: a subscriber of its observation topic and a publisher of its move topic. The learner:
        the publisher of the actor parameters and a subscriber of the experiences (training only). The
        recorder: one more subscriber of every topic the sim publishes.
        """
        rec = int(self.settings.wait_for_recorder)
        learner = int(self.settings.wait_for_learner and self.settings.training_episodes > 0)
        if learner and self.count_publishers(qos.ACTOR_PARAMETERS) == 0:
            return False
        wanted = [(p, 1 + rec) for p in self.obs_pubs] + [(self.exp_pub, learner + rec)]
        wanted += [(p, rec) for p in (self.uav_pub, self.users_pub, self.metrics_pub, self.marker_pub) if p]
        return all(pub.get_subscription_count() >= n for pub, n in wanted) and all(
            self.count_publishers(qos.move_topic(m)) > 0 for m in range(self.env.n_uavs))

    # ------------------------------------------------------------------ callbacks
    def _on_tick(self) -> None:
        now = time.monotonic()
        try:
            if self.phase == "waiting":
                ready = self.peers_ready()
                if ready and self._ready_since is None:
                    self._ready_since = now
                    self.get_logger().info(f"every peer is up after {now - self._created:.1f} s")
                settled = ready and now - self._ready_since >= self.settings.startup_settle_s
                if self.total_episodes == 0:
                    self._finish_run()
                elif settled or now - self._created >= self.settings.startup_timeout_s:
                    if not ready:
                        self.get_logger().warning("startup timeout: starting without every peer")
                    self.phase = "running"
                    self._run_started = now
                    self._start_episode(now)
            elif self.phase == "running":
                if self.lockstep.is_open and self.lockstep.expired(now):
                    self._advance(now)
                elif not self.lockstep.is_open and now >= self._next_open_at:
                    self._open_step(now)
        except Exception as exc:  # a bug, not bad input: stop the fleet with an error
            self.get_logger().error(f"simulation failed: {exc!r}")
            self.phase = "done"
            self.finish(1)

    def _on_move(self, msg: Move) -> None:
        if not self.auth.accept_move(msg):
            return  # not from UAV m's agent: dropped, counted, logged at a rate limit
        try:
            move = convert.parse_move(msg, self.env.n_actions)
        except MalformedError as exc:
            self._drop(exc.reason, str(exc))
            return
        reason = self.lockstep.offer(move.uav_id, move.episode, move.step, move.action, move.policy_version)
        if reason is not None:
            self._drop(reason, f"move of UAV {move.uav_id} for ({move.episode}, {move.step})")
            return
        if self.lockstep.complete:
            try:
                self._advance(time.monotonic())
            except Exception as exc:
                self.get_logger().error(f"simulation failed: {exc!r}")
                self.phase = "done"
                self.finish(1)

    def _drop(self, reason: str, what: str) -> None:
        n = self.drops.add(reason)
        self.get_logger().warning(f"dropped {what}: {reason} ({n} so far)", throttle_duration_sec=1.0)

    # ------------------------------------------------------------------ the lockstep
    @property
    def mode(self) -> str:
        return mode_of(self.episode, self.settings.training_episodes)

    def epsilon(self) -> float:
        if self.mode == INFERENCE:
            return 0.0
        return self.training.epsilon(self.episode, self.step_index, self.steps_per_episode)

    def _start_episode(self, now: float) -> None:
        self.current = self.env.reset(episode_seeds=[episode_seed(self.settings.seed, self.episode)])
        self.step_index = 0
        self.accumulator.reset()
        self._open_step(now)

    def _open_step(self, now: float) -> None:
        """Open the next step from the current full output (after a reset or a pause)."""
        out = self.current
        stamp = self._publish_observations(now, out.observations[0], out.info.alive[0])
        self._publish_views(stamp, out, self.step_index)
        if not out.info.alive[0].any():  # nobody to wait for
            self._advance(now)

    def _publish_observations(self, now: float, observations: np.ndarray, alive: np.ndarray) -> Any:
        """Open ``(episode, step_index)`` in the lockstep and publish every UAV's observation; the stamp."""
        self.lockstep.open(self.episode, self.step_index, alive, now)
        stamp = self.get_clock().now().to_msg()
        explore, eps = self.mode == TRAINING, self.epsilon()
        for m, pub in enumerate(self.obs_pubs):
            pub.publish(self.auth.sign_observation(convert.observation_msg(
                stamp, self.episode, self.step_index, m, observations[m], alive[m], explore, eps,
                reuse=self._obs_msgs[m])))
        return stamp

    def _publish_views(self, stamp: Any, out: StepOutput, step: int) -> None:
        """UAV states, users and markers; built only when someone subscribes (they are for viewing)."""
        info = out.info
        if self.uav_pub.get_subscription_count():
            for msg in convert.uav_state_msgs(stamp, self.episode, step, info.uav_xy[0], info.gps_xy[0],
                                              info.altitude_m[0], info.energy_j[0], self.env.battery_j,
                                              info.alive[0]):
                self.uav_pub.publish(msg)
        if self.users_pub.get_subscription_count():
            self.users_pub.publish(convert.users_msg(
                stamp, self.episode, step, out.reward[0], info.overlap[0], info.user_xy[0],
                info.traffic_class[0], info.requested_rate_mbps[0], info.serving_uav[0], info.rate_mbps[0],
                info.shannon_mbps[0], info.sinr_db[0], info.qos[0]))
        now = time.monotonic()
        if (self.marker_pub is not None and now - self._last_markers >= MARKER_PERIOD_S
                and self.marker_pub.get_subscription_count()):
            self._last_markers = now
            self.marker_pub.publish(fleet_markers(stamp, info.uav_xy[0], info.altitude_m[0], info.alive[0],
                                                  info.user_xy[0], info.serving_uav[0], self.coverage_m))

    def _advance(self, now: float) -> None:
        """Close the open step, apply the joint action, publish what follows from it."""
        closed = self.lockstep.close(now)
        self.latencies.append(closed.latency_s)
        if closed.timed_out:
            self.get_logger().warning(
                f"episode {closed.episode} step {closed.step}: no move from UAV(s) {list(closed.timed_out)} "
                f"within {self.settings.move_timeout_s} s, playing hover ({self.lockstep.total_timeouts} "
                f"timeouts so far)", throttle_duration_sec=1.0)
        before = self.current
        observed = self.env.move(closed.actions[None, :])  # env.step in two halves (MobileAccessEnv.move)
        self.steps_done += 1
        version = max(closed.policy_versions)
        self.newest_version = max(self.newest_version, version)
        last = (bool(observed.done[0]) or bool(observed.terminal[0])
                or self.step_index + 1 >= self.steps_per_episode)
        step, self.step_index = self.step_index, self.step_index + 1
        # the next observations first (unless paced or last): the agents choose while the links are evaluated
        open_stamp = (self._publish_observations(now, observed.observations[0], observed.alive[0])
                      if not last and self.settings.step_period_s == 0.0 else None)
        after = self.env.outcome()
        self.current = after
        if open_stamp is not None:
            self._publish_views(open_stamp, after, self.step_index)
        stamp = self.get_clock().now().to_msg()
        if self.mode == TRAINING:
            self.exp_pub.publish(self.auth.sign_experience(convert.experience_msg(
                stamp, self.episode, step, before.state[0], before.observations[0], closed.actions,
                float(after.reward[0]), after.state[0], after.observations[0], last,
                bool(after.terminal[0]))))
        info = after.info
        self.accumulator.add(float(after.reward[0]), float(info.support_rate[0]), float(info.total_qos[0]),
                             float(info.overlap[0]), info.energy_used_j[0], info.energy_j[0],
                             len(closed.timed_out), max(version, 0))
        if last:
            self._end_episode(stamp, now)
        elif self.settings.step_period_s > 0.0:
            self._next_open_at = now + max(self.settings.step_period_s - closed.latency_s, 0.0)

    def _end_episode(self, stamp: Any, now: float) -> None:
        self._publish_views(stamp, self.current, self.step_index)  # the state after the last move
        summary = self.accumulator.summary(self.episode, self.mode, self.epsilon())
        self.summaries.append(summary)
        self.metrics_pub.publish(convert.metrics_msg(stamp, summary))
        self.get_logger().info(summary.one_line())
        self.episode += 1
        if self.episode >= self.total_episodes:
            self._finish_run()
            return
        if self.settings.episode_pause_s > 0.0:
            self.current = self.env.reset(episode_seeds=[episode_seed(self.settings.seed, self.episode)])
            self.step_index = 0
            self.accumulator.reset()
            self._next_open_at = now + self.settings.episode_pause_s
        else:
            self._start_episode(now)

    def _finish_run(self) -> None:
        self.phase = "done"
        self._run_wall = time.monotonic() - self._run_started if self._run_started else 0.0
        for pub in (self.exp_pub, self.metrics_pub):  # let reliable readers have everything
            pub.wait_for_all_acked(Duration(seconds=2.0))
        stats = self.statistics()
        self.get_logger().info(
            f"done: {stats['episodes']} episodes, {stats['steps']} steps, "
            f"{stats['steps_per_s']:.1f} steps/s, "
            f"step latency p50 {stats['latency_p50_ms']:.2f} ms p99 {stats['latency_p99_ms']:.2f} ms, "
            f"{stats['move_timeouts']} move timeouts, {self.drops.total} dropped moves")
        if self.settings.summary_path:
            path = Path(self.settings.summary_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(json.dumps(stats, indent=2))
            tmp.replace(path)
        if self.settings.shutdown_when_done:
            self.finish(0)

    def statistics(self) -> dict[str, Any]:
        """Run statistics and per-episode metrics (the summary file's content)."""
        lat = np.asarray(self.latencies) * 1e3
        wall = self._run_wall if self.phase == "done" else time.monotonic() - self._run_started
        return {
            "episodes": len(self.summaries),
            "steps": self.steps_done,
            "wall_s": wall,
            "steps_per_s": self.steps_done / wall if wall > 0 else 0.0,
            "latency_p50_ms": float(np.percentile(lat, 50)) if lat.size else 0.0,
            "latency_p99_ms": float(np.percentile(lat, 99)) if lat.size else 0.0,
            "move_timeouts": int(self.lockstep.total_timeouts),
            "move_timeouts_per_uav": self.lockstep.timeouts_per_uav.tolist(),
            "dropped_moves": self.drops.as_dict(),
            "authenticated": self.auth.enabled,
            "auth_rejections": self.auth.counts(),  # forged/unsigned moves (also in dropped_moves)
            "newest_policy_version": self.newest_version,
            "per_episode": [s.__dict__ for s in self.summaries],
        }


def main(argv: list[str] | None = None) -> int:
    return main_for(SimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
