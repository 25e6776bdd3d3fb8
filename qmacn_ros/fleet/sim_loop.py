"""The simulator's control loop, without ROS: waiting for peers, lockstep steps, episodes, sync, finish.

:class:`SimLoop` owns the environment (``MobileAccessEnv``, batch 1) and the :class:`Lockstep`. Every
method takes the input (a move, a status, a clock value ``now`` in seconds of any monotonic clock) and
returns the *effects* the node carries out, in order (:mod:`qmacn_ros.fleet.sim_effects`): publish these
observations (``OpenStep``), these views (``Views``), this experience (``ExperienceOut``), these metrics
(``MetricsOut``), log this (``Log``), finish (``Finish``). What the graph shows of the peers is
:mod:`qmacn_ros.fleet.peers`, the run statistics' summary :mod:`qmacn_ros.fleet.sim_summary`. The node
(``nodes/sim_node.py``) only converts and publishes; the loop is unit-tested with a fake clock
(``test/test_fleet_sim_loop.py``).

Phases: ``waiting`` (for every peer, then ``startup_settle_s``; or the startup timeout) -> ``syncing``
(episode boundary, ``sync: episode`` only) -> ``running`` (one step open at a time, or held by
backpressure / pacing / a pause) -> ... -> ``draining`` (the last state is published; waiting for a
reporting recorder to have written it, at most ``recorder_timeout_s``) -> ``done``.

* **Episode-boundary synchronisation** (``sync: episode``, the default): episode ``e`` starts only when
  the learner has ingested the last training episode before it (its status says ``episodes_through >=
  e``; a learner that restarted meanwhile counts as done with it) and every agent that publishes a
  status runs the learner's newest version. Then which parameters play which step does not depend on
  timing, and one seed gives one run. Waiting longer than ``sync_timeout_s`` starts the episode anyway
  (logged, counted). A move made with an older version than the one the episode started on is dropped
  (``old_parameters``; the UAV hovers): an agent that rejoins after a link flap or a restart may answer
  its first observation before the learner's packets reach it. ``sync: async`` starts at once
  (parameters arrive whenever they arrive) and takes any version.
* **Recorder backpressure**: while a recorder reports its progress, the next step is not opened while it
  is more than ``max_steps_ahead`` states ahead of the last ``UserStates`` the recorder wrote, unless
  the recorder has been silent for ``recorder_timeout_s`` (a dead recorder does not stop the fleet) or
  the step has been held that long (each hold is bounded; both are logged and counted as
  ``backpressure_timeouts``). "Written" is the recorder's: a state whose ``UserStates`` and every
  ``UavState`` are in the bag (``qmacn_ros.bag.progress``). After the last state the sim waits the same
  way until the recorder has written all of it, so that fleet.sh stops a recorder with nothing queued.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qmacn_ros.env import MobileAccessEnv, StepOutput, load_env_config
from qmacn_ros.env.episode_metrics import EpisodeAccumulator, EpisodeRecord, StepMetrics
from qmacn_ros.fleet.effects import Log
from qmacn_ros.fleet.lockstep import Lockstep
from qmacn_ros.fleet.peers import PeerCounts, Peers
from qmacn_ros.fleet.schedule import INFERENCE, TRAINING, mode_of
from qmacn_ros.fleet.settings import MAX_STEPS_AHEAD, SYNC_EPISODE, SimSettings
from qmacn_ros.fleet.sim_effects import ExperienceOut, Finish, MetricsOut, OpenStep, Views
from qmacn_ros.fleet.sim_summary import RunStats
from qmacn_ros.interface import topics
from qmacn_ros.interface.profile import env_digest
from qmacn_ros.interface.status import AgentStatus, LearnerStatus, RecorderStatus
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.schema import load_section
from qmacn_ros.seeding import fleet_episode_seed

if TYPE_CHECKING:  # only annotated: the loop itself never signs, checks or counts messages
    from qmacn_ros.fleet.drops import DropCounter
    from qmacn_ros.fleet.guard import Guard

WAITING, SYNCING, RUNNING, DRAINING, DONE = "waiting", "syncing", "running", "draining", "done"
__all__ = ["DONE", "DRAINING", "RUNNING", "SYNCING", "WAITING", "SimLoop"]


@dataclass
class _Sync:
    started_at: float
    learner_boot: int | None  # the learner's boot id when the episode before started
    needs_learner: bool
    through: int  # the learner must have ingested episodes < through


class SimLoop:
    """See the module docstring. ``env`` is a fresh ``MobileAccessEnv(config, batch_size=1)``."""

    def __init__(self, env: MobileAccessEnv, training: Any, settings: SimSettings) -> None:
        self.env, self.training, self.s = env, training, settings
        self.steps_per_episode = (min(settings.max_steps_per_episode, env.steps_per_episode)
                                  if settings.max_steps_per_episode else env.steps_per_episode)
        self.total_episodes = settings.training_episodes + settings.inference_episodes
        self.lockstep = Lockstep(env.n_uavs, env.n_actions, settings.move_timeout_s)
        self.tick_period_s = min(0.05, settings.move_timeout_s / 4.0)  # the timer: the timeouts' resolution
        self.env_digest = env_digest(env.config)  # with every observation and experience
        self.accumulator = EpisodeAccumulator(1, env.n_uavs)
        self.summaries: list[EpisodeRecord] = []
        self.stats = RunStats()
        self.newest_version = 0
        self.phase = WAITING
        self.episode = 0
        self.step_index = 0
        self.current: StepOutput | None = None
        self.learner: LearnerStatus | None = None
        self.agents: list[AgentStatus | None] = [None] * env.n_uavs
        self.recorder: RecorderStatus | None = None
        self._recorder_seen_at = 0.0
        self._present: tuple[bool, ...] = (True,) * env.n_uavs
        self._learner_present = True
        self._created: float | None = None
        self._ready_since: float | None = None
        self._next_open_at = 0.0
        self._held_since: float | None = None
        self._silence_logged = False
        self._sync: _Sync | None = None
        self._episode_learner_boot: int | None = None
        self._episode_base: dict[int, int] = {}  # episode -> global index of its state k = 0
        self._states = 0  # global index of the next state to open
        self.run_started: float | None = None
        self.run_wall = 0.0

    @classmethod
    def from_profile(cls, profile: str | Path, settings: SimSettings) -> SimLoop:
        """The loop on a fresh environment of ``profile`` (batch 1, seeded ``settings.seed``) with its
        training section; ``settings.max_steps_ahead`` must fit the per-step topics' depths."""
        env = MobileAccessEnv(load_env_config(str(profile)), batch_size=1, seed=settings.seed)
        loop = cls(env, load_section(profile, "training", TrainingConfig), settings)
        topics.check_steps_ahead(settings.max_steps_ahead, env.n_uavs, MAX_STEPS_AHEAD)
        return loop

    # ------------------------------------------------------------------ queries
    @property
    def mode(self) -> str:
        return mode_of(self.episode, self.s.training_episodes)

    @property
    def wants_peers(self) -> bool:
        """The node should pass :class:`Peers` to :meth:`tick` (graph queries cost; only when needed)."""
        return self.phase in (WAITING, SYNCING)

    def peers(self, c: PeerCounts) -> Peers:
        """Every agent, the learner and the recorder (as configured) are matched on the sim's topics.

        An agent: a subscriber of its observation topic, a publisher of its move topic and of its policy
        status (the first sync point waits for an agent only once its status publisher is seen). The
        learner (``wait_for_learner``): the publisher of the actor parameters and of its status, in
        inference runs too (its status names the version every agent must fly), and a subscriber of the
        experiences (training only). The recorder: one more subscriber of every topic the sim publishes
        (and its own status, _tick_waiting).
        """
        rec = int(self.s.wait_for_recorder)
        learner = self.s.wait_for_learner
        trains = int(learner and self.s.training_episodes > 0)
        ready = ((not learner or (c.parameter_pubs > 0 and c.learner_status_pubs > 0))
                 and all(k >= 1 + rec for k in c.observation_subs) and c.experience_subs >= trains + rec
                 and all(k >= rec for k in c.view_subs) and all(k > 0 for k in c.move_pubs)
                 and all(k > 0 for k in c.agent_status_pubs))
        return Peers(ready, tuple(k > 0 for k in c.agent_status_pubs), c.learner_status_pubs > 0)

    def describe(self) -> str:
        """The run in one line (the sim's first log line)."""
        s = self.s
        return (f"{self.env.n_uavs} UAVs, {self.env.n_users} users, {self.steps_per_episode} steps per "
                f"episode, {s.training_episodes} training + {s.inference_episodes} inference episodes, move "
                f"timeout {s.move_timeout_s} s, sync {s.sync}")

    def epsilon(self) -> float:
        if self.mode == INFERENCE:
            return 0.0
        return self.training.epsilon(self.episode, self.step_index, self.steps_per_episode)

    # ------------------------------------------------------------------ inputs
    def tick(self, now: float, peers: Peers | None = None) -> list:
        """The periodic timer: startup, sync and move timeouts, held or paced steps."""
        fx: list = []
        if peers is not None:
            self._present = tuple(peers.agents) or self._present
            self._learner_present = peers.learner
        if self.phase == WAITING:
            self._tick_waiting(now, peers, fx)
        elif self.phase == SYNCING:
            self._try_sync(now, fx)
        elif self.phase == RUNNING:
            if self.lockstep.is_open and self.lockstep.expired(now):
                self._advance(now, fx)
            elif not self.lockstep.is_open:
                self._try_open(now, fx)
        elif self.phase == DRAINING:
            self._try_done(now, fx)
        return fx

    def on_move(self, now: float, uav_id: int, episode: int, step: int, action: int,
                policy_version: int) -> tuple[str | None, list]:
        """Offer a (well-formed) move: the drop reason or None, and the effects."""
        reason = self.lockstep.offer(uav_id, episode, step, action, policy_version)
        fx: list = []
        if reason is None and self.lockstep.complete:
            self._advance(now, fx)
        return reason, fx

    def on_status(self, now: float, status: AgentStatus | LearnerStatus | RecorderStatus, uav_id: int = -1
                  ) -> list:
        """A peer's status: agent ``uav_id``'s, the learner's or the recorder's (by its type)."""
        if isinstance(status, AgentStatus):
            return self.on_agent_status(now, uav_id, status)
        if isinstance(status, LearnerStatus):
            return self.on_learner_status(now, status)
        return self.on_recorder_status(now, status)

    def on_learner_status(self, now: float, status: LearnerStatus) -> list:
        if self.learner is not None and status.boot_id != self.learner.boot_id:
            self._restarted("learner")
        self.learner = status
        return self._wake(now)

    def on_agent_status(self, now: float, uav_id: int, status: AgentStatus) -> list:
        if not 0 <= uav_id < self.env.n_uavs:
            return []
        old = self.agents[uav_id]
        if old is not None and old.boot_id != status.boot_id:
            self._restarted(f"agent_{uav_id}")
        self.agents[uav_id] = status
        return self._wake(now)

    def on_recorder_status(self, now: float, status: RecorderStatus) -> list:
        if self.recorder is not None and status.boot_id != self.recorder.boot_id:
            self._restarted("recorder")
        self.recorder, self._recorder_seen_at, self._silence_logged = status, now, False
        return self._wake(now)

    def _wake(self, now: float) -> list:
        fx: list = []
        if self.phase == SYNCING:
            self._try_sync(now, fx)
        elif self.phase == RUNNING and not self.lockstep.is_open and self._held_since is not None:
            self._try_open(now, fx)
        elif self.phase == DRAINING:
            self._try_done(now, fx)
        return fx

    def _restarted(self, who: str) -> None:
        self.stats.restarts_seen[who] = self.stats.restarts_seen.get(who, 0) + 1

    # ------------------------------------------------------------------ startup
    def _tick_waiting(self, now: float, peers: Peers | None, fx: list) -> None:
        if self._created is None:
            self._created = now
        ready = bool(peers is not None and peers.ready) and (
            not self.s.wait_for_recorder or (self.recorder is not None and self.recorder.matched))
        if ready and self._ready_since is None:
            self._ready_since = now
            fx.append(Log("info", f"every peer is up after {now - self._created:.1f} s"))
        settled = ready and now - self._ready_since >= self.s.startup_settle_s
        if self.total_episodes == 0:
            self._finish(now, fx)
        elif settled or now - self._created >= self.s.startup_timeout_s:
            if not ready:
                fx.append(Log("warning", "startup timeout: starting without every peer"))
            self.run_started = now
            self._reset_episode()
            self._begin_episode(now, fx)

    # ------------------------------------------------------------------ episodes and sync
    def _reset_episode(self) -> None:
        seed = fleet_episode_seed(self.s.seed, self.episode, self.s.training_episodes)  # the offline run's
        self.current = self.env.reset(episode_seeds=[seed])
        self.step_index = 0
        self.accumulator.reset()
        self._episode_base[self.episode] = self._states

    def _begin_episode(self, now: float, fx: list) -> None:
        """The env is reset for ``self.episode``: sync (if configured), then open its first step."""
        if self.s.sync == SYNC_EPISODE:
            training_before = min(self.episode, self.s.training_episodes)  # episodes the learner must hold
            needs_learner = self.s.wait_for_learner and self.s.training_episodes > 0
            self._sync = _Sync(now, self._episode_learner_boot, needs_learner, training_before)
            self.phase = SYNCING
            self._try_sync(now, fx)
        else:
            self._start_running(now, fx)

    def sync_missing(self) -> list[str]:
        """What the open sync point still waits for (empty: it can start)."""
        sync = self._sync
        assert sync is not None
        missing = []
        learner = self.learner
        if learner is None:
            if self._learner_present:  # its status names the version the agents must hold (also inference)
                missing.append("the learner's status")
        elif (sync.needs_learner and learner.episodes_through < sync.through and
              (sync.learner_boot is None or learner.boot_id == sync.learner_boot)):
            missing.append(f"the learner (has episodes < {learner.episodes_through}, needs < {sync.through})")
        required = learner.version if learner is not None else 0
        lagging = [m for m, a in enumerate(self.agents)
                   if self._present[m] and (a is None or a.version < required)]
        if lagging:
            missing.append(f"agents {lagging} on v{required}")
        return missing

    def _try_sync(self, now: float, fx: list) -> None:
        sync = self._sync
        missing = self.sync_missing()
        waited = now - sync.started_at
        if missing and waited < self.s.sync_timeout_s:
            return
        if missing:
            self.stats.sync_timeouts += 1
            fx.append(Log("warning", f"episode {self.episode}: still waiting after {waited:.1f} s for "
                                     f"{'; '.join(missing)}: starting anyway"))
        self.stats.sync_waits += 1
        self.stats.sync_wait_s += waited
        self._sync = None
        self._start_running(now, fx)

    def _start_running(self, now: float, fx: list) -> None:
        self.phase = RUNNING
        self._episode_learner_boot = self.learner.boot_id if self.learner is not None else None
        if self.s.sync == SYNC_EPISODE:  # the version the episode is played with, at least
            self.lockstep.min_version = self.learner.version if self.learner is not None else 0
        self._try_open(now, fx)

    # ------------------------------------------------------------------ steps
    def states_ahead(self) -> int | None:
        """How many states the sim is ahead of the recorder's last written one (None: no usable report)."""
        rec = self.recorder
        if rec is None or rec.step is None or rec.step[0] not in self._episode_base:
            return None
        return self._states - (self._episode_base[rec.step[0]] + rec.step[1])

    def waits(self, now: float) -> tuple[float, float, int | None, bool]:
        """What the loop waits on at ``now``: how long the open sync point has waited (s, 0: none), how long
        backpressure has held the next step (s, 0: not), :meth:`states_ahead`, and whether the recorder fell
        silent while behind (the sim then runs without backpressure)."""
        sync, held = self._sync, self._held_since
        return (now - sync.started_at if sync is not None else 0.0, now - held if held is not None else 0.0,
                self.states_ahead(), self._silence_logged)

    def _held(self, now: float, fx: list) -> bool:
        """Backpressure: the recorder is too far behind (and not silent for too long)."""
        ahead = self.states_ahead()
        if ahead is None or ahead <= self.s.max_steps_ahead:
            return False
        if now - self._recorder_seen_at >= self.s.recorder_timeout_s:
            if not self._silence_logged:
                self._silence_logged = True
                self.stats.backpressure_timeouts += 1
                fx.append(Log("warning", f"the recorder has been silent for {self.s.recorder_timeout_s} s "
                                         "(dead?): going on without backpressure until it reports again"))
            return False
        if self._held_since is not None and now - self._held_since >= self.s.recorder_timeout_s:
            self.stats.backpressure_timeouts += 1  # a recorder that reports but never catches up
            fx.append(Log("warning", f"held {now - self._held_since:.1f} s for the recorder "
                                     f"(recorder_timeout_s): opening the next step anyway", throttle=True))
            return False
        return True

    def _try_open(self, now: float, fx: list) -> None:
        if now < self._next_open_at:
            return
        if self._held(now, fx):
            if self._held_since is None:
                self._held_since = now
                self.stats.backpressure_waits += 1
            return
        if self._held_since is not None:
            self.stats.backpressure_wait_s += now - self._held_since
            self._held_since = None
        out = self.current
        self._open(now, out.observations[0], out.info.alive[0], fx)
        fx.append(Views(self.episode, self.step_index, out))
        if not out.info.alive[0].any():  # nobody to wait for
            self._advance(now, fx)

    def _open(self, now: float, observations: np.ndarray, alive: np.ndarray, fx: list) -> None:
        self.lockstep.open(self.episode, self.step_index, alive, now)
        self._states += 1
        fx.append(OpenStep(self.episode, self.step_index, observations, alive, self.mode == TRAINING,
                           self.epsilon()))

    def _advance(self, now: float, fx: list) -> None:
        """Close the open step, apply the joint action, emit what follows from it."""
        closed = self.lockstep.close(now)
        self.stats.latencies.append(closed.latency_s)
        if closed.timed_out:
            text = (f"episode {closed.episode} step {closed.step}: no move from UAV(s) "
                    f"{list(closed.timed_out)} within {self.s.move_timeout_s} s, playing hover "
                    f"({self.lockstep.total_timeouts} timeouts so far)")
            fx.append(Log("warning", text, throttle=True))
        before = self.current
        observed = self.env.move(closed.actions[None, :])  # env.step in two halves (MobileAccessEnv.move)
        self.stats.steps_done += 1
        version = max(closed.policy_versions)
        self.newest_version = max(self.newest_version, version)
        terminated = bool(observed.terminated[0])
        truncated = bool(observed.truncated[0]) or self.step_index + 1 >= self.steps_per_episode
        last = terminated or truncated
        step, self.step_index = self.step_index, self.step_index + 1
        # the next observations first (unless paced, held or last): the agents choose while the links
        # are evaluated
        early = not last and self.s.step_period_s == 0.0 and not self._held(now, fx)
        if early:
            self._open(now, observed.observations[0], observed.alive[0], fx)
        after = self.env.outcome()
        self.current = after
        if early:
            fx.append(Views(self.episode, self.step_index, after))
        if self.mode == TRAINING:
            fx.append(ExperienceOut(self.episode, step, before.state[0], before.observations[0],
                                    closed.actions, float(after.reward[0]), after.state[0],
                                    after.observations[0], terminated=terminated, truncated=truncated))
        self.accumulator.add(StepMetrics.of(after), timeouts=len(closed.timed_out),
                             policy_version=max(version, 0))
        if last:
            self._end_episode(now, fx)
        elif not early:
            if self.s.step_period_s > 0.0:
                self._next_open_at = now + max(self.s.step_period_s - closed.latency_s, 0.0)
            self._try_open(now, fx)

    def _end_episode(self, now: float, fx: list) -> None:
        fx.append(Views(self.episode, self.step_index, self.current))  # the state after the last move
        self._states += 1
        summary = self.accumulator.record(self.episode, self.mode, self.epsilon())
        self.summaries.append(summary)
        fx.append(MetricsOut(summary))
        fx.append(Log("info", summary.one_line()))
        self.episode += 1
        if self.episode >= self.total_episodes:
            self._finish(now, fx)
            return
        self._reset_episode()
        self._next_open_at = now + self.s.episode_pause_s
        self._begin_episode(now, fx)

    def _finish(self, now: float, fx: list) -> None:
        """Every step is played (the run's wall time ends here): drain the recorder, then finish."""
        self.run_wall = now - self.run_started if self.run_started is not None else 0.0
        self.phase, self._held_since = DRAINING, now
        self._try_done(now, fx)

    def _try_done(self, now: float, fx: list) -> None:
        """Finish once a reporting recorder has written the last state (``states_ahead`` 1: the newest
        published one is the one written), or it is silent, or ``recorder_timeout_s`` has passed."""
        ahead = self.states_ahead()
        behind = ahead is not None and ahead > 1 and now - self._recorder_seen_at < self.s.recorder_timeout_s
        if behind and now - self._held_since < self.s.recorder_timeout_s:
            return
        if behind:
            self.stats.backpressure_timeouts += 1
            fx.append(Log("warning", f"the recorder is still {ahead - 1} states behind after "
                                     f"{self.s.recorder_timeout_s} s: finishing anyway"))
        self.stats.final_drain_s = now - self._held_since
        self.phase, self._held_since = DONE, None
        fx.append(Finish(0))

    # ------------------------------------------------------------------ statistics
    def statistics(self, now: float, drops: DropCounter | None = None, auth: Guard | None = None
                   ) -> dict[str, Any]:
        """Run statistics and per-episode metrics (the summary file's content); with the node's moves
        dropped (``drops``) and its authentication (``auth``) when given."""
        st = self.stats
        lat = np.asarray(st.latencies) * 1e3
        wall = (self.run_wall if self.phase in (DONE, DRAINING) or self.run_started is None
                else now - self.run_started)
        node = {} if drops is None else {"dropped_moves": drops.as_dict()}
        if auth is not None:  # forged/unsigned moves (also in dropped_moves)
            node.update(authenticated=auth.enabled, auth_rejections=auth.counts())
        return {
            "episodes": len(self.summaries),
            "steps": st.steps_done,
            "wall_s": wall,
            "steps_per_s": st.steps_done / wall if wall > 0 else 0.0,
            "latency_p50_ms": float(np.percentile(lat, 50)) if lat.size else 0.0,
            "latency_p99_ms": float(np.percentile(lat, 99)) if lat.size else 0.0,
            "move_timeouts": int(self.lockstep.total_timeouts),
            "move_timeouts_per_uav": self.lockstep.timeouts_per_uav.tolist(),
            "newest_policy_version": self.newest_version,
            "sync": self.s.sync,
            "sync_waits": st.sync_waits,
            "sync_wait_s": st.sync_wait_s,
            "sync_timeouts": st.sync_timeouts,
            "backpressure_waits": st.backpressure_waits,
            "backpressure_wait_s": st.backpressure_wait_s,
            "backpressure_timeouts": st.backpressure_timeouts,
            "final_drain_s": st.final_drain_s,
            "restarts_seen": dict(sorted(st.restarts_seen.items())),
            "per_episode": [s.summary_entry() for s in self.summaries],
            **node,
        }
