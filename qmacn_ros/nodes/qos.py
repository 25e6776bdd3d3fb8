"""QoS profiles of the fleet's topics (docs/architecture.md "Topics"; the reasons are in docs/fleet.md).

* reliable where a lost message would corrupt the lockstep or learning (observations, moves,
  experiences, parameters, metrics),
* transient local where a late joiner needs the latest value at once (actor parameters, metrics),
* reliable with a deep history where the data is recorded and analysed (UAV and user states): a
  reliable KEEP_LAST writer never blocks the sim, and with the sim's backpressure (``max_steps_ahead``,
  docs/recording.md "Lossless recording") nothing the recorder has not taken is ever overwritten,
* best effort where the data is only for viewing (markers).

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
LEARNER_STATUS = f"{NAMESPACE}/learner_status"  # std_msgs/UInt64MultiArray, qmacn_ros.fleet.status
RECORDER_STATUS = f"{NAMESPACE}/recorder_status"

# Writer history depths: the sim runs at most max_steps_ahead (<= 50) steps ahead of the recorder, so
# every per-step topic keeps more than that many steps (UavState: one message per UAV and step).
STEP_DEPTH = 100
UAV_STATES_DEPTH = 1000


def observation_topic(uav_id: int) -> str:
    return f"{NAMESPACE}/uav_{uav_id}/observation"


def move_topic(uav_id: int) -> str:
    return f"{NAMESPACE}/uav_{uav_id}/move"


def agent_status_topic(uav_id: int) -> str:
    return f"{NAMESPACE}/uav_{uav_id}/policy_status"


def check_steps_ahead(max_steps_ahead: int, n_uavs: int, limit: int) -> None:
    """The writers' depths must hold ``max_steps_ahead`` steps (+ 2) of every per-step topic."""
    from qmacn_ros.configuration import ConfigError

    if max_steps_ahead > limit or (max_steps_ahead + 2) * n_uavs > UAV_STATES_DEPTH:
        raise ConfigError("sim.max_steps_ahead", f"{max_steps_ahead} steps of {n_uavs} UavState messages do "
                                                 f"not fit the writer history ({UAV_STATES_DEPTH})")


def _profile(depth: int, reliable: bool, transient_local: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


def uav_states_qos() -> QoSProfile:
    return _profile(UAV_STATES_DEPTH, reliable=True)


def users_qos() -> QoSProfile:
    return _profile(STEP_DEPTH, reliable=True)


def observation_qos() -> QoSProfile:
    return _profile(STEP_DEPTH, reliable=True)


def move_qos() -> QoSProfile:
    return _profile(STEP_DEPTH, reliable=True)


def status_qos() -> QoSProfile:
    """Learner, agent and recorder status: the latest value, also for a late subscriber."""
    return _profile(1, reliable=True, transient_local=True)


def experience_qos() -> QoSProfile:
    return _profile(1000, reliable=True)


def actor_parameters_qos(n_uavs: int) -> QoSProfile:
    """Depth = M: the latest packet of every actor stays available to late-joining agents."""
    return _profile(max(int(n_uavs), 1), reliable=True, transient_local=True)


def episode_metrics_qos() -> QoSProfile:
    return _profile(100, reliable=True, transient_local=True)


READER_DEPTH = 256


def reader_qos(profile: QoSProfile) -> QoSProfile:
    """``profile`` for a subscriber of authenticated messages (qmacn_ros/fleet/auth.py): a deep history, so
    that a burst of messages from a participant without the fleet's keys (rejected once read) cannot push
    genuine ones out of it before they are read. The depth is the reader's own: it changes no match."""
    profile.depth = max(profile.depth, READER_DEPTH)
    return profile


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
    if topic in (LEARNER_STATUS, RECORDER_STATUS) or topic.endswith("/policy_status"):
        return status_qos()
    if topic.endswith("/observation"):
        return observation_qos()
    if topic.endswith("/move"):
        return move_qos()
    raise ValueError(f"not a fleet topic: {topic}")
