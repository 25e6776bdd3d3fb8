"""QoS profiles of the fleet's topics (docs/architecture.md "Topics"; the reasons are in docs/fleet.md).

* reliable where a lost message would corrupt the lockstep or learning (observations, moves,
  experiences, parameters, metrics),
* transient local where a late joiner needs the latest value at once (actor parameters, metrics),
* best effort where the data is only for viewing (UAV and user states, markers).

The recorder subscribes with :func:`recording_qos` so that it matches each publisher.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NAMESPACE = "/fleet"
UAV_STATES = f"{NAMESPACE}/uav_states"
USERS = f"{NAMESPACE}/users"
EXPERIENCE = f"{NAMESPACE}/experience"
ACTOR_PARAMETERS = f"{NAMESPACE}/actor_parameters"
EPISODE_METRICS = f"{NAMESPACE}/episode_metrics"
MARKERS = f"{NAMESPACE}/markers"


def observation_topic(uav_id: int) -> str:
    return f"{NAMESPACE}/uav_{uav_id}/observation"


def move_topic(uav_id: int) -> str:
    return f"{NAMESPACE}/uav_{uav_id}/move"


def _profile(depth: int, reliable: bool, transient_local: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


def uav_states_qos() -> QoSProfile:
    return _profile(50, reliable=False)


def users_qos() -> QoSProfile:
    return _profile(10, reliable=False)


def observation_qos() -> QoSProfile:
    return _profile(10, reliable=True)


def move_qos() -> QoSProfile:
    return _profile(10, reliable=True)


def experience_qos() -> QoSProfile:
    return _profile(1000, reliable=True)


def actor_parameters_qos(n_uavs: int) -> QoSProfile:
    """Depth = M: the latest packet of every actor stays available to late-joining agents."""
    return _profile(max(int(n_uavs), 1), reliable=True, transient_local=True)


def episode_metrics_qos() -> QoSProfile:
    return _profile(100, reliable=True, transient_local=True)


def markers_qos() -> QoSProfile:
    return _profile(5, reliable=False)


def recording_qos(topic: str, n_uavs: int) -> QoSProfile:
    """A subscription QoS that matches the publisher of ``topic`` (best effort for viewing topics)."""
    if topic == UAV_STATES:
        return uav_states_qos()
    if topic == USERS:
        return users_qos()
    if topic == MARKERS:
        return markers_qos()
    if topic == EXPERIENCE:
        return experience_qos()
    if topic == ACTOR_PARAMETERS:
        return actor_parameters_qos(n_uavs)
    if topic == EPISODE_METRICS:
        return episode_metrics_qos()
    if topic.endswith("/observation"):
        return observation_qos()
    if topic.endswith("/move"):
        return move_qos()
    raise ValueError(f"not a fleet topic: {topic}")
