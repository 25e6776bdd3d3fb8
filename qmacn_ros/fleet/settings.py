"""ROS parameters of the fleet's nodes (``config/fleet.yaml``), validated like the profile sections.

Each node reads its declared parameters into a mapping and builds one of these dataclasses with
:func:`qmacn_ros.configuration.build`, so a bad ``-p`` value is rejected naming ``<node>.<parameter>``.
An empty ``profile`` means the embedded default profile (``share/qmacn_ros/config/default.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from qmacn_ros.configuration import bounded

EVENTS = "events"
SINGLE_THREADED = "single_threaded"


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

    profile: str = ""
    seed: int = bounded(0, ge=0, doc="seed of the environment (episode e is reset with seed + e)")
    training_episodes: int = bounded(2, ge=0, doc="episodes in training mode (epsilon-greedy, experiences)")
    inference_episodes: int = bounded(1, ge=0, doc="episodes in inference mode afterwards (greedy)")
    max_steps_per_episode: int = bounded(0, ge=0, doc="cut episodes to this many steps; 0 = the profile's")
    move_timeout_s: float = bounded(1.0, gt=0.0, doc="wait for the moves of one step; missing ones hover")
    startup_timeout_s: float = bounded(60.0, ge=0.0, doc="wait for agents (and learner) before step 0")
    startup_settle_s: float = bounded(0.0, ge=0.0, doc="then wait this long for the remaining matches")
    wait_for_learner: bool = True
    wait_for_recorder: bool = False  # also wait for a subscriber of /fleet/uav_states before step 0
    episode_pause_s: float = bounded(0.0, ge=0.0, doc="pause between episodes (lets the learner train)")
    step_period_s: float = bounded(0.0, ge=0.0, doc="minimum wall time per step (0 = as fast as possible)")
    publish_markers: bool = True
    summary_path: str = ""
    shutdown_when_done: bool = True


@dataclass(frozen=True)
class AgentSettings(NodeSettings):
    """Parameters of one ``agent`` node."""

    uav_id: int = bounded(-1, ge=0, doc="which UAV m this agent flies (required)")
    profile: str = ""
    seed: int = bounded(0, ge=0, doc="seed of the exploration RNG (offset by uav_id)")
    torch_threads: int = bounded(1, ge=1)


@dataclass(frozen=True)
class LearnerSettings(NodeSettings):
    """Parameters of the ``learner`` node."""

    profile: str = ""
    seed: int = bounded(0, ge=0, doc="seed of the networks' initial parameters and of sampling")
    checkpoint_path: str = ""
    resume: bool = True
    publish_every_updates: int = bounded(1, ge=1, doc="K: publish actor parameters every K updates")
    checkpoint_every_updates: int = bounded(10, ge=1)
    learning_starts: int = bounded(0, ge=0, doc="transitions before training; 0 = the profile's")
    updates_per_episode: int = bounded(0, ge=0, doc="update rounds per episode; 0 = the profile's")
    torch_threads: int = bounded(1, ge=1)
