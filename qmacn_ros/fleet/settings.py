"""ROS parameters of the fleet's nodes (``config/fleet.yaml``), validated like the profile sections.

Each node reads its declared parameters into a mapping and builds one of these dataclasses with
:func:`qmacn_ros.schema.build`, so a bad ``-p`` value is rejected naming ``<node>.<parameter>``.
An empty ``profile`` means the embedded default profile (``share/qmacn_ros/config/default.yaml``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from qmacn_ros.schema import ConfigError, bounded

EVENTS = "events"
SINGLE_THREADED = "single_threaded"
SYNC_EPISODE = "episode"  # SimSettings.sync: episode boundaries are synchronisation points
SYNC_ASYNC = "async"  # parameters are used whenever they arrive
MAX_STEPS_AHEAD = 50  # bound of SimSettings.max_steps_ahead (the writers' history depths allow it)


@dataclass(frozen=True)
class NodeSettings:
    """What every lockstep node (sim, agent, learner) shares."""

    executor: Literal["events", "single_threaded"] = bounded(
        EVENTS, doc="rclpy executor: 'events' (rclpy.experimental.EventsExecutor, C++ event queue) or "
                    "'single_threaded' (rclpy's Python wait-set executor)")
    # message authentication (qmacn_ros/fleet/auth.py): on unless switched off explicitly
    authenticate: bool = True
    key_dir: str = ""  # the fleet's keys (qmacn-keys DIR); required while authenticate is true


@dataclass(frozen=True)
class SimSettings(NodeSettings):
    """Parameters of the ``sim`` node."""

    profile: str = bounded("", doc="profile YAML (world, networks, training); empty = the embedded default")
    seed: int = bounded(0, ge=0, doc="seed of the run: its episodes are the offline run's of this seed "
                                     "(training, then evaluation episodes; seeding.fleet_episode_seed)")
    training_episodes: int = bounded(2, ge=0, doc="episodes in training mode (epsilon-greedy, experiences)")
    inference_episodes: int = bounded(1, ge=0, doc="episodes in inference mode afterwards (greedy)")
    max_steps_per_episode: int = bounded(0, ge=0, doc="cut episodes to this many steps; 0 = the profile's")
    move_timeout_s: float = bounded(1.0, gt=0.0, doc="wait for the moves of one step; missing ones hover, s")
    startup_timeout_s: float = bounded(60.0, ge=0.0, doc="wait this long for every peer before step 0, s")
    startup_settle_s: float = bounded(0.0, ge=0.0, doc="once every peer is seen, wait this long more, s")
    wait_for_learner: bool = bounded(True, doc="wait for the learner before step 0 (its status names "
                                               "the version to fly, inference too) and for its "
                                               "acknowledgement at episode boundaries (sync)")
    wait_for_recorder: bool = bounded(False, doc="wait until the recorder matched every topic before step 0")
    sync: Literal["episode", "async"] = bounded(
        SYNC_EPISODE, doc="'episode': episode e+1 starts when every agent runs the parameters the learner "
                          "published after episode e (one seed, one run); 'async': parameters are used "
                          "whenever they arrive")
    sync_timeout_s: float = bounded(30.0, gt=0.0, doc="longest wait at an episode boundary, then start "
                                                      "anyway (logged and counted), s")
    max_steps_ahead: int = bounded(20, ge=1, le=MAX_STEPS_AHEAD,
                                   doc="backpressure: run at most this many steps ahead of what the "
                                       "recorder reports written")
    recorder_timeout_s: float = bounded(5.0, gt=0.0, doc="a recorder silent this long no longer holds the "
                                                         "fleet back (dead or restarting), nor holds one "
                                                         "step longer, s")
    episode_pause_s: float = bounded(0.0, ge=0.0, doc="pause between episodes, s")
    step_period_s: float = bounded(0.0, ge=0.0, doc="minimum wall time per step, s (0 = as fast as possible)")
    publish_markers: bool = bounded(True, doc="publish /fleet/markers (RViz) while someone subscribes")
    summary_path: str = bounded("", doc="write the run statistics (JSON) here at the end; empty = do not")
    shutdown_when_done: bool = bounded(True, doc="exit (status 0) when the last episode is done")


def algorithms() -> tuple[str, ...]:
    """The algorithms a fleet can fly: the registry's (``qmacn_ros.learning.algorithms.ALGORITHMS``)."""
    from qmacn_ros.learning.algorithms import ALGORITHMS  # here: it loads torch, which the recorder needs not

    return tuple(ALGORITHMS)


@dataclass(frozen=True)
class NetworkSettings(NodeSettings):
    """What the nodes with networks (agent, learner) share: the algorithm."""

    # a string checked against the registry (a Literal would import it, and torch, into every node);
    # nodes/common.parameter_descriptor lists the "choices" like a Literal's
    algo: str = dataclasses.field(default="qmacn", metadata={
        "bounds": {}, "choices": algorithms,
        "doc": "the algorithm whose networks the node builds (qmacn_ros/learning/algorithms.py ALGORITHMS); "
               "the same for the learner and the agents (an agent flies whatever architecture the "
               "learner's packets name, but starts with this one's)"})

    def __post_init__(self) -> None:
        if self.algo not in algorithms():
            raise ConfigError("algo", f"must be one of {list(algorithms())}, got {self.algo!r}")


@dataclass(frozen=True)
class AgentSettings(NetworkSettings):
    """Parameters of one ``agent`` node."""

    uav_id: int = bounded(-1, ge=0, le=255, doc="which UAV m this agent flies (required)")
    profile: str = bounded("", doc="profile YAML; must be the sim's; empty = the embedded default")
    seed: int = bounded(0, ge=0, doc="seed of the initial actor (as the learner's) and of the exploration "
                                     "and shot RNGs (seeding.agent_action_seed, agent_shot_seed)")
    shots: int = bounded(0, ge=0, le=1_000_000, doc="estimate the quantum actor's expectations from this "
                                                    "many sampled bitstrings per decision, as a QPU does "
                                                    "(0: the profile's actor.shots, exact by default)")
    move_readers: int = bounded(1, ge=1, le=64, doc="readers of this agent's moves its first move waits for "
                                                    "(the sim; fleet.sh passes 2 when the recorder records):"
                                                    " a restarted agent's first moves reach every reader")
    move_readers_wait_s: float = bounded(2.0, ge=0.0, le=60.0, doc="the longest that first wait (then logged "
                                                                   "and the move sent)")
    torch_threads: int = bounded(1, ge=1, doc="torch intra-op threads")


@dataclass(frozen=True)
class LearnerSettings(NetworkSettings):
    """Parameters of the ``learner`` node."""

    profile: str = bounded("", doc="profile YAML; must be the sim's; empty = the embedded default")
    seed: int = bounded(0, ge=0, doc="seed of the networks' initial parameters and of sampling")
    checkpoint_path: str = bounded("", doc="resume checkpoint (written every checkpoint_every_updates "
                                           "updates and on shutdown); empty = none")
    policy_file: str = bounded("", doc="fly this policy: load the actors' parameters from this policy file "
                                       "or checkpoint before publishing v1 "
                                       "(qmacn_ros/interface/policy_file.py); empty = the seed's actors")
    resume: bool = bounded(True, doc="resume from checkpoint_path at start if it exists")
    publish_every_updates: int = bounded(1, ge=1, doc="K: publish actor parameters every K updates")
    checkpoint_every_updates: int = bounded(10, ge=1, doc="write the checkpoint every this many updates")
    learning_starts: int = bounded(0, ge=0, doc="transitions before training; 0 = the profile's")
    updates_per_episode: int = bounded(0, ge=0, doc="update rounds per episode; 0 = the profile's")
    training_episodes: int = bounded(-1, ge=-1, doc="episodes the sim trains (fleet.sh passes --training): "
                                                    "the replay buffer holds at most the transitions they "
                                                    "produce; -1 = unknown, the profile's buffer_capacity")
    torch_threads: int = bounded(1, ge=1, doc="torch intra-op threads")
