"""rclpy QoS profiles of the fleet's topics, made from the table of :mod:`qmacn_ros.interface.topics`.

The names, message types and QoS (writers' and readers', and the reasons for them) are that table's;
this module turns a row's QoS into a ``QoSProfile`` (:func:`profile`, what the nodes' publishers and
subscriptions use) and names each row's full topic and writer profile for tests and tools.
:func:`recording_qos` is the profile of a topic's publisher, which a subscriber (the recorder) must match.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from qmacn_ros.interface import topics
from qmacn_ros.interface.topics import Qos

NAMESPACE = topics.NAMESPACE
STEP_DEPTH, UAV_STATES_DEPTH = topics.STEP_DEPTH, topics.UAV_STATES_DEPTH  # writer history depths

UAV_STATES = topics.UAV_STATES.name()
USERS = topics.USERS.name()
EXPERIENCE = topics.EXPERIENCE.name()
ACTOR_PARAMETERS = topics.ACTOR_PARAMETERS.name()
EPISODE_METRICS = topics.EPISODE_METRICS.name()
MARKERS = topics.MARKERS.name()
LEARNER_STATUS = topics.LEARNER_STATUS.name()  # std_msgs/UInt64MultiArray, qmacn_ros.interface.status
RECORDER_STATUS = topics.RECORDER_STATUS.name()


def observation_topic(uav_id: int) -> str:
    return topics.OBSERVATION.name(uav_id)


def move_topic(uav_id: int) -> str:
    return topics.MOVE.name(uav_id)


def agent_status_topic(uav_id: int) -> str:
    return topics.AGENT_STATUS.name(uav_id)


def profile(qos: Qos) -> QoSProfile:
    """The rclpy profile of a table row's QoS (history KEEP_LAST)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=qos.depth,
        reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local else DurabilityPolicy.VOLATILE,
    )


def uav_states_qos() -> QoSProfile:
    return profile(topics.UAV_STATES.qos(0))


def users_qos() -> QoSProfile:
    return profile(topics.USERS.qos(0))


def observation_qos() -> QoSProfile:
    return profile(topics.OBSERVATION.qos(0))


def move_qos() -> QoSProfile:
    return profile(topics.MOVE.qos(0))


def status_qos() -> QoSProfile:
    """Learner, agent and recorder status: the latest value, also for a late subscriber."""
    return profile(topics.LEARNER_STATUS.qos(0))


def experience_qos() -> QoSProfile:
    return profile(topics.EXPERIENCE.qos(0))


def actor_parameters_qos(n_uavs: int) -> QoSProfile:
    """Depth = M: the latest packet of every actor stays available to late-joining agents."""
    return profile(topics.ACTOR_PARAMETERS.qos(n_uavs))


def episode_metrics_qos() -> QoSProfile:
    return profile(topics.EPISODE_METRICS.qos(0))


def markers_qos() -> QoSProfile:
    return profile(topics.MARKERS.qos(0))


def recording_qos(topic: str, n_uavs: int) -> QoSProfile:
    """A subscription QoS that matches the publisher of ``topic`` (its table row's)."""
    row, _ = topics.lookup(topic)
    return profile(row.qos(n_uavs))
