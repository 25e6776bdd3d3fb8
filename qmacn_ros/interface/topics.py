"""The fleet's topics: name, message type and QoS as plain data (docs/architecture.md "Topics").

One table serves the nodes (every publisher and subscription of the sim, agent, learner and recorder
is made from a row; :mod:`qmacn_ros.nodes.qos` turns a row's :class:`Qos` into an rclpy ``QoSProfile``),
the recorder (which topics it subscribes at start, with which QoS, stored as the topic's offered QoS
in the bag) and the bag side (which message type a topic carries). No rclpy here.

The reasons for each QoS (docs/fleet.md):

* reliable where a lost message would corrupt the lockstep or learning (observations, moves,
  experiences, parameters, metrics),
* transient local where a late joiner needs the latest value at once (actor parameters, metrics, statuses),
  and on the moves: an agent's last moves reach a reader that matches it anew (the recorder, when the
  agent's link returns after longer than the DDS participant lease, could otherwise miss the moves the
  sim took before the recorder matched again),
* reliable with a deep history where the data is recorded and analysed (UAV and user states): a
  reliable KEEP_LAST writer never blocks the sim, and with the sim's backpressure (``max_steps_ahead``,
  docs/recording.md "Lossless recording") nothing the recorder has not taken is ever overwritten,
* reliable where the data is only for viewing (markers, the standard views): RViz's displays subscribe
  reliable (depth 5) by default and would not match a best-effort writer; a reliable KEEP_LAST writer
  still never blocks the sim. Transient local for the markers, so a late RViz draws the latest fleet at
  once. The standard views (``view``: standard messages of what ``UavState``/``UserStates`` carry, for
  RViz, Foxglove, map tools) are not recorded: the recorder neither subscribes them at start nor when it
  discovers them, unless its ``topics`` names them (the bag would hold the same data twice, and the sim
  would build them every step for it).
* ``/diagnostics`` as ``diagnostic_updater`` publishes it (reliable, volatile, depth 1), so that
  ``ros2 topic echo``, the diagnostic aggregator and rqt's monitors connect; recorded (small, and it
  tells what happened).
* ``/clock``, ``/tf`` and ``/tf_static`` as the standard tools offer them (rclcpp's ClockQoS, tf2_ros's
  broadcasters), so rclpy's TimeSource, tf2 listeners and RViz connect; not recorded (``qmacn-play
  --clock`` makes ``/clock`` from the bag's timestamps; the poses are in ``UavState``).

A subscriber may keep a deeper history than the writer (:meth:`Qos.reader`; the depth is the reader's
own, it changes no match): a reader of authenticated messages keeps its row's ``reader_depth``
(``READER_DEPTH`` samples; the sim's move readers ``MOVE_READER_DEPTH``), so that a burst of messages from
a participant without the fleet's keys (rejected once read) cannot push genuine ones out of it before they
are read (docs/fleet.md "Authentication", "Bounded cost per message"); the recorder keeps
``RECORDER_DEPTH``, so that a recorder busy for a moment does not overwrite what it received.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

from qmacn_ros.schema import ConfigError

NAMESPACE = "/fleet"

RELIABLE, BEST_EFFORT = "reliable", "best_effort"
VOLATILE, TRANSIENT_LOCAL = "volatile", "transient_local"

# Writer history depths: the sim runs at most max_steps_ahead (<= 50) steps ahead of the recorder, so
# every per-step topic keeps more than that many steps (UavState: one message per UAV and step).
STEP_DEPTH = 100
UAV_STATES_DEPTH = 1000
UAV_STATES_STEPS = 52  # ... and at least this many steps of every UAV (50 + 2), for fleets beyond 19 UAVs
N_UAVS_DEPTH = None  # a depth of one sample per UAV (the latest packet of every actor)
# Reader history depths (Qos.reader).
READER_DEPTH = 256  # a subscriber of authenticated messages (the agents, the learner, the sim)
# the sim's move readers: a keyless flood of 20 000 junk moves/s fills 256 samples in 13 ms, less than a
# loaded machine may leave the sim unscheduled; 4096 hold 0.2 s of it (docs/fleet.md "Bounded cost per
# message")
MOVE_READER_DEPTH = 4096
RECORDER_DEPTH = 1000  # the recorder
VIEW_DEPTH = 10  # the standard views (RViz reads depth 5)


@dataclass(frozen=True)
class Qos:
    """A writer's QoS (history KEEP_LAST): the names are rosbag2's (``reliable``, ``transient_local``...)."""

    reliability: str
    durability: str
    depth: int

    @property
    def reliable(self) -> bool:
        return self.reliability == RELIABLE

    @property
    def transient_local(self) -> bool:
        return self.durability == TRANSIENT_LOCAL

    def reader(self, depth: int = READER_DEPTH) -> Qos:
        """This QoS for a subscriber that keeps at least ``depth`` samples (reliability, durability kept)."""
        return Qos(self.reliability, self.durability, max(self.depth, depth))


@dataclass(frozen=True)
class Topic:
    """One row of the table. ``relative`` is the name below the namespace (an absolute one, ``/name``,
    is that name under any namespace: the graph-wide standard topics); ``{m}`` marks a per-UAV topic."""

    relative: str
    msgtype: str  # "pkg/msg/Name", as rosbag2 stores it
    reliability: str
    durability: str
    depth: int | None  # None: the number of UAVs (N_UAVS_DEPTH)
    recorded: bool  # the recorder subscribes it at start (the others only when discovered)
    view: bool = False  # a standard-message view: the recorder records it only if its ``topics`` names it
    steps: int = 0  # a topic of one message per UAV and step: the depth holds at least this many steps
    reader_depth: int = READER_DEPTH  # what a reader of it keeps (Qos.reader)

    @property
    def per_uav(self) -> bool:
        return "{m}" in self.relative

    def name(self, uav_id: int | None = None, namespace: str = NAMESPACE) -> str:
        """The topic's full name (``uav_id`` for a per-UAV topic)."""
        if self.per_uav != (uav_id is not None):
            raise ValueError(f"{self.relative}: a UAV id is {'needed' if self.per_uav else 'not taken'}")
        relative = self.relative.format(m=int(uav_id)) if self.per_uav else self.relative
        return relative if self.absolute else f"{namespace.rstrip('/')}/{relative}"

    @property
    def absolute(self) -> bool:
        """A graph-wide name (``/diagnostics``), the same under every namespace."""
        return self.relative.startswith("/")

    def qos(self, n_uavs: int) -> Qos:
        depth = max(int(n_uavs), 1) if self.depth is None else max(self.depth, self.steps * int(n_uavs))
        return Qos(self.reliability, self.durability, depth)

    def uav_of(self, topic: str) -> int | None:
        """The UAV of ``topic`` if it is this per-UAV topic under any namespace, else None."""
        if not self.per_uav:
            return None
        match = re.search("/" + re.escape(self.relative).replace(r"\{m\}", r"(\d+)") + "$", topic)
        return int(match.group(1)) if match else None


def _row(relative: str, msgtype: str, depth: int | None, reliable: bool = True, transient_local: bool = False,
         recorded: bool = True, view: bool = False) -> Topic:
    return Topic(relative, msgtype, RELIABLE if reliable else BEST_EFFORT,
                 TRANSIENT_LOCAL if transient_local else VOLATILE, depth, recorded and not view, view)


_STATUS = "std_msgs/msg/UInt64MultiArray"  # layouts: qmacn_ros.interface.status
UAV_STATES = dataclasses.replace(_row("uav_states", "qmacn_msgs/msg/UavState", UAV_STATES_DEPTH),
                                 steps=UAV_STATES_STEPS)
USERS = _row("users", "qmacn_msgs/msg/UserStates", STEP_DEPTH)
OBSERVATION = _row("uav_{m}/observation", "qmacn_msgs/msg/Observation", STEP_DEPTH)
MOVE = dataclasses.replace(_row("uav_{m}/move", "qmacn_msgs/msg/Move", STEP_DEPTH, transient_local=True),
                           reader_depth=MOVE_READER_DEPTH)
EXPERIENCE = _row("experience", "qmacn_msgs/msg/Experience", 1000)
ACTOR_PARAMETERS = _row("actor_parameters", "qmacn_msgs/msg/ActorParameters", N_UAVS_DEPTH,
                        transient_local=True)
EPISODE_METRICS = _row("episode_metrics", "qmacn_msgs/msg/EpisodeMetrics", 100, transient_local=True)
MARKERS = _row("markers", "visualization_msgs/msg/MarkerArray", 5, transient_local=True)
LEARNER_STATUS = _row("learner_status", _STATUS, 1, transient_local=True, recorded=False)
AGENT_STATUS = _row("uav_{m}/policy_status", _STATUS, 1, transient_local=True, recorded=False)
RECORDER_STATUS = _row("recorder_status", _STATUS, 1, transient_local=True, recorded=False)
# every node's health (fleet/diagnostics.py), as diagnostic_updater publishes it: reliable, volatile, depth 1
DIAGNOSTICS = _row("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", 1)
# simulated time and frames (interface/sim_time.py, interface/frames.py; docs/fleet.md): /clock as rclcpp's
# ClockQoS (best effort, depth 1: what rclpy's TimeSource subscribes), /tf and /tf_static as tf2_ros's
# broadcasters offer them (reliable depth 100; reliable, transient local, depth 1)
CLOCK = _row("/clock", "rosgraph_msgs/msg/Clock", 1, reliable=False, recorded=False)
TF = _row("/tf", "tf2_msgs/msg/TFMessage", 100, recorded=False)
TF_STATIC = _row("/tf_static", "tf2_msgs/msg/TFMessage", 1, transient_local=True, recorded=False)
# the standard views beside the custom messages (fleet/standard_views.py; docs/fleet.md "Standard topics")
ODOMETRY = _row("uav_{m}/odom", "nav_msgs/msg/Odometry", VIEW_DEPTH, view=True)
GPS_FIX = _row("uav_{m}/gps/fix", "sensor_msgs/msg/NavSatFix", VIEW_DEPTH, view=True)
BATTERY = _row("uav_{m}/battery", "sensor_msgs/msg/BatteryState", VIEW_DEPTH, view=True)
USER_POSES = _row("users/poses", "geometry_msgs/msg/PoseArray", VIEW_DEPTH, view=True)
STANDARD_VIEWS = (USER_POSES, ODOMETRY, GPS_FIX, BATTERY)

TOPICS: tuple[Topic, ...] = (UAV_STATES, USERS, EXPERIENCE, ACTOR_PARAMETERS, EPISODE_METRICS, MARKERS,
                             LEARNER_STATUS, RECORDER_STATUS, DIAGNOSTICS, CLOCK, TF, TF_STATIC, OBSERVATION,
                             MOVE, AGENT_STATUS, *STANDARD_VIEWS)


def lookup(topic: str, namespace: str = NAMESPACE) -> tuple[Topic, int | None]:
    """The row of the full name ``topic`` and its UAV (None for a fleet-wide topic); ValueError if none."""
    for row in TOPICS:
        if row.absolute and row.relative == topic:
            return row, None
    prefix = namespace.rstrip("/") + "/"
    if topic.startswith(prefix):
        for row in TOPICS:
            uav = row.uav_of(topic)
            if (uav is not None and row.name(uav, namespace) == topic) or (
                    not row.per_uav and row.name(namespace=namespace) == topic):
                return row, uav
    raise ValueError(f"not a fleet topic: {topic}")


def is_view(topic: str, namespace: str = NAMESPACE) -> bool:
    """Whether the full name ``topic`` is one of the standard views (a row with ``view``)."""
    try:
        return lookup(topic, namespace)[0].view
    except ValueError:
        return False


def fleet_topics(n_uavs: int, namespace: str = NAMESPACE, recorded_only: bool = False
                 ) -> dict[str, tuple[Topic, Qos]]:
    """Every full topic name of a fleet of ``n_uavs`` UAVs, its row and QoS: the fleet-wide topics, then
    UAV by UAV the per-UAV ones (the order the recorder subscribes them in)."""
    rows = [row for row in TOPICS if row.recorded or not recorded_only]
    names = [(row, None) for row in rows if not row.per_uav]
    names += [(row, m) for m in range(n_uavs) for row in rows if row.per_uav]
    return {row.name(uav, namespace): (row, row.qos(n_uavs)) for row, uav in names}


def check_steps_ahead(max_steps_ahead: int, n_uavs: int, limit: int) -> None:
    """The writers' depths must hold ``max_steps_ahead`` steps (+ 2) of every per-step topic."""
    depth = UAV_STATES.qos(n_uavs).depth
    if max_steps_ahead > limit or (max_steps_ahead + 2) * n_uavs > depth:
        raise ConfigError("sim.max_steps_ahead", f"{max_steps_ahead} steps of {n_uavs} UavState messages do "
                                                 f"not fit the writer history ({depth})")
