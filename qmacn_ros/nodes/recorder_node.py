"""``ros2 run qmacn_ros recorder``: writes the fleet's topics to a rosbag2 (MCAP) bag.

Subscriptions are raw (``raw=True``): each message arrives as the CDR bytes the publisher sent and is
written unchanged with :class:`qmacn_ros.bag.writer.BagWriter`, stamped with the recorder's receive
time (like ``ros2 bag record``).

* At start it subscribes the recorded topics of the fleet's topic table (:mod:`qmacn_ros.interface.topics`,
  ``n_uavs`` per-UAV pairs) with the QoS their publishers offer, so nothing published after the recorder
  is up is missed.
* Every ``discovery_period_s`` it also subscribes any other topic under ``namespace`` that has a
  publisher, with a QoS adapted to the publishers (best effort if any offers best effort; transient
  local if all offer it).
* ``topics`` (comma-separated) restricts recording to those names; the standard views (Odometry,
  NavSatFix, BatteryState, PoseArray: the table's ``view`` rows) are recorded only when named there.
* It publishes its status on ``/fleet/recorder_status`` (:mod:`qmacn_ros.interface.status`): whether every
  per-UAV move subscription has matched a publisher (the sim waits for that before step 0), and the
  ``(episode, step)`` of the last state whose ``UserStates`` *and* every ``UavState`` are written
  (:class:`qmacn_ros.bag.progress.StateProgress`; the sim's backpressure).
* Each callback writes every message its subscription holds, not just one (:data:`DRAIN_MAX`): the
  executor takes one message per subscription per wait, which let the ``UavState`` topic (M messages a
  step) fall behind the others by M - 1 messages a step (docs/recording.md "Lossless recording"). What
  one callback takes is checked and written as a batch with one clock read: each of its messages is
  stamped that receive time, in arrival order (a flood costs no clock read and no flush check per
  message; docs/fleet.md "Attacks on a running fleet"). The
  move topics keep the sim's move readers' depth (``topics.MOVE_READER_DEPTH``), so that a keyless flood
  of junk moves, which the recorder writes as it writes everything, does not push the genuine moves out
  of its history before they are written (docs/fleet.md "Bounded cost per message").
* ``append``: continue an existing bag in a new file (a restarted recorder, ``scripts/fleet.sh``).
* Before it writes a message of a table topic that has limits (every recorded and discovered fleet topic
  but ``/diagnostics``; :mod:`qmacn_ros.fleet.recorded_limits`, sized by ``profile`` scaled to
  ``n_uavs``), the message passes :class:`qmacn_ros.fleet.admission.Admission`'s check of its raw bytes:
  an oversized or malformed one is not written, counted per reason (its drop counter: ``/diagnostics``,
  the closing log line) and logged at most once a second (docs/fleet.md "Bounded cost per message").
  Other topics are written as they arrive.

It closes the bag (``metadata.yaml``) on Ctrl-C, SIGTERM or after ``max_duration_s``; killed with SIGKILL
it leaves a bag readable up to its last flush (``flush_interval_s``; see docs/recording.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.bag.progress import StateProgress
from qmacn_ros.bag.writer import BagWriter, BagWriterConfig, qos_profile
from qmacn_ros.fleet import auth
from qmacn_ros.fleet import diagnostics as health
from qmacn_ros.fleet.admission import Admission
from qmacn_ros.fleet.recorded_limits import recorded_limits, recorder_sizes
from qmacn_ros.interface import topics
from qmacn_ros.interface.cdr import header_episode_step
from qmacn_ros.interface.profile import resolve_profile
from qmacn_ros.interface.scale import load_scaled
from qmacn_ros.interface.status import RecorderStatus, new_boot_id
from qmacn_ros.interface.topics import RECORDER_DEPTH
from qmacn_ros.nodes import admitted, diagnostics
from qmacn_ros.nodes import qos as fleet_qos
from qmacn_ros.nodes.clock import steady_timer
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for, message_class
from qmacn_ros.schema import ConfigError, bounded


@dataclass(frozen=True)
class RecorderSettings(BagWriterConfig):
    """ROS parameters of the recorder node: the bag writer's (split and flush) plus these."""

    bag_path: str = bounded("", doc="new bag directory; empty = bags/fleet_<UTC time>")
    append: bool = bounded(False, doc="continue bag_path in a new file if it exists (a restarted recorder)")
    namespace: str = bounded(topics.NAMESPACE, doc="topics discovered under this namespace are recorded")
    topics: str = bounded("", doc="comma-separated topic names: record only these; empty = all fleet topics")
    n_uavs: int = bounded(4, ge=1, le=255, doc="number of UAVs (per-UAV observation/move topics)")
    profile: str = bounded("", doc="profile YAML of the fleet (scaled to n_uavs): the size limits of what "
                                   "is written; empty = the embedded default")
    discovery_period_s: float = bounded(0.5, gt=0.0, doc="period of the search for new topics, s")
    max_duration_s: float = bounded(0.0, ge=0.0, doc="stop and close the bag after this long, s; 0 = never")
    authenticate: bool = bounded(False, doc="sign the status with recorder.sign of key_dir (the sim of an "
                                            "authenticating fleet takes no unsigned one)")
    key_dir: str = bounded("", doc="the fleet's keys (qmacn-keys DIR); needed while authenticate is true")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.namespace.startswith("/"):
            raise ConfigError("namespace", f"must start with '/', got {self.namespace!r}")
        for name in self.topic_list():
            if not name.startswith("/"):
                raise ConfigError("topics", f"topic names must be absolute, got {name!r}")

    def topic_list(self) -> list[str]:
        return [t.strip() for t in self.topics.split(",") if t.strip()]

    def writer_config(self) -> BagWriterConfig:
        return BagWriterConfig(**{f.name: getattr(self, f.name) for f in fields(BagWriterConfig)})


def bag_qos(profile: QoSProfile) -> object:
    """The rosbags description of an rclpy QoS profile (stored as the topic's offered QoS)."""
    reliability = "best_effort" if profile.reliability == ReliabilityPolicy.BEST_EFFORT else "reliable"
    durability = "transient_local" if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile"
    return qos_profile(reliability, durability, max(int(profile.depth), 1))


STATUS_EVERY = 4  # report the progress after it advanced this many states (and on the status timer)
STATUS_PERIOD_S = 0.05
DRAIN_MAX = 1000  # at most this many more messages of one subscription per callback (then the others' turn)


def adapted_qos(offered: list[QoSProfile], depth: int = RECORDER_DEPTH) -> QoSProfile:
    """A subscription QoS that matches every offered profile and keeps what they keep."""
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)
    transient = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        depth=max([depth, *[int(p.depth) for p in offered]]),
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


class RecorderNode(FleetNode):
    """Records topics to a bag; :meth:`close` finishes the bag."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("recorder", **kwargs)
        self.settings = declare_settings(self, RecorderSettings, "recorder")
        s = self.settings
        path = Path(s.bag_path or f"bags/fleet_{time.strftime('%Y%m%d_%H%M%S', time.gmtime())}")
        if path.exists() and not (s.append and path.is_dir()):
            raise ConfigError("recorder.bag_path", f"{path} exists already; a recorder only writes new bags "
                                                   "(-p append:=true continues one)")
        self.writer = BagWriter(path, s.writer_config(), append=s.append)
        for line in self.writer.continued:
            self.get_logger().warning(f"continuing {path}: {line}")
        # what may be written: each table topic's limits (fleet/recorded_limits.py), checked raw
        sizes = recorder_sizes(load_scaled(resolve_profile(s.profile), s.n_uavs))
        self.limits = recorded_limits(sizes, s.namespace)
        self.admission = Admission(None, self.drops, self.get_logger().warning)
        self.boot_id = new_boot_id()
        self.auth = auth.recorder_auth(s.authenticate, s.key_dir, boot_id=self.boot_id)  # fleet/auth.py
        self._own_status = topics.RECORDER_STATUS.name()
        self._users_topic = topics.USERS.name(namespace=s.namespace)
        self._uav_states_topic = topics.UAV_STATES.name(namespace=s.namespace)
        self.status_pub = self.publisher(topics.RECORDER_STATUS)
        self.progress = StateProgress(s.n_uavs)
        self._last_step: tuple[int, int] | None = None  # the progress last reported
        self._flushed_step: tuple[int, int] | None = None  # the last reported
        self._unreported = 0
        self._matched = False
        self.counts: dict[str, int] = {}
        self.dropped: dict[str, str] = {}
        self.write_errors: dict[str, int] = {}
        self._recorded_subs: dict[str, object] = {}
        self._started = time.monotonic()
        wanted = s.topic_list()
        self._wanted = set(wanted) if wanted else None
        # the table's recorded topics (interface/topics.py), with the QoS their publishers offer (the bag
        # stores that) and the recorder's own deep history
        for topic, (row, offered) in topics.fleet_topics(s.n_uavs, s.namespace, recorded_only=True).items():
            if self._wanted is None or topic in self._wanted:
                depth = max(RECORDER_DEPTH, row.reader_depth)  # the sim's move readers' depth, at least
                self._subscribe(topic, row.msgtype, fleet_qos.profile(offered.reader(depth)),
                                qos_profile(offered.reliability, offered.durability, offered.depth))
        self.progress.with_uav_states = self._uav_states_topic in self._recorded_subs
        self._discover()
        steady_timer(self, s.discovery_period_s, self._discover)  # wall time, also with use_sim_time
        steady_timer(self, min(s.flush_interval_s, 0.5), self._tick)
        steady_timer(self, STATUS_PERIOD_S, self._status_tick)
        self.diagnostics = diagnostics.attach(self, health.RecorderDiagnostics, "recorder",
                                              health.judge_recorder, self._health)
        files = self.writer.earlier_files
        self.get_logger().info(f"recording {len(self._recorded_subs)} topics to {path}"
                               + (f" (continued after {files} earlier file(s))" if files else ""))

    def _subscribe(self, topic: str, msgtype: str, profile: QoSProfile, offered: object) -> None:
        try:
            cls = message_class(msgtype)
            self.writer.add_topic(topic, msgtype, [offered])
        except (ImportError, AttributeError, KeyError, ValueError) as exc:
            if topic not in self.dropped:
                self.get_logger().warning(f"not recording {topic} ({msgtype}): {exc}")
            self.dropped[topic] = str(exc)
            return
        self.counts[topic] = 0
        self._recorded_subs[topic] = self.create_subscription(
            cls, topic, lambda data, t=topic: self._on_message(t, data), profile, raw=True
        )

    def _on_message(self, topic: str, data: bytes) -> None:
        """Write this message and what else the subscription holds (up to DRAIN_MAX) as one batch."""
        sub = self._recorded_subs.get(topic)
        self._write(topic, admitted.take(sub, DRAIN_MAX, [data]) if sub is not None else [data])

    def _write(self, topic: str, batch: list[bytes]) -> None:
        """Write the admitted messages of ``batch`` (one topic, in arrival order) with one receive-time
        clock read: each is stamped that time (bag/writer.py ``write_batch``; on sim time the step's)."""
        if self.writer.closed:  # a callback still queued while the node shuts down
            return
        limit = self.limits.get(topic)
        if limit is not None:  # oversized or malformed ones are counted and logged, not written
            admits = self.admission.admits
            batch = [data for data in batch if admits(topic, data, limit)]
            if not batch:
                return
        try:
            self.writer.write_batch(topic, self.get_clock().now().nanoseconds, batch)
        except OSError as exc:  # disk full, bag removed...: keep running, say so once per topic
            if self.write_errors.get(topic, 0) == 0:
                self.get_logger().error(f"cannot write {topic} to the bag: {exc}")
            self.write_errors[topic] = self.write_errors.get(topic, 0) + len(batch)
            return
        self.counts[topic] += len(batch)
        if topic == self._users_topic:
            self._progress(batch, self.progress.users)
        elif topic == self._uav_states_topic:
            self._progress(batch, self.progress.uav_state)

    def _progress(self, batch: list[bytes], written: Callable[[int, int], None]) -> None:
        """Count each state message of ``batch`` as written; report every STATUS_EVERY new states."""
        for data in batch:
            try:
                episode, step = header_episode_step(data)
            except ValueError:
                continue
            written(episode, step)
            last = self.progress.written()
            if last is not None and last != self._last_step:
                self._last_step = last
                self._unreported += 1
                if self._unreported >= STATUS_EVERY:
                    self._publish_status()

    def _publish_status(self) -> None:
        """Flush, then report: the progress the sim sees is on disk (a killed recorder loses at most the
        sim's max_steps_ahead steps plus what DDS still held)."""
        self._unreported = 0
        if self._last_step is not None and not self.writer.closed:
            try:
                self.writer.flush()
                self._flushed_step = self._last_step
            except OSError as exc:  # disk full...: logged, the node keeps running
                self.get_logger().error(f"cannot flush the bag: {exc}", throttle_duration_sec=10.0)
        status = RecorderStatus(self.boot_id, self._matched, self._last_step)
        self.status_pub.publish(UInt64MultiArray(data=self.auth.sign_status(status.encode())))

    def _health(self, now: float) -> health.RecorderHealth:
        w = self.writer
        return health.RecorderHealth(now, str(w.path), w.written, w.flushed, w.pending_bytes,
                                     0.0 if w.closed else w.flush_age(), self._last_step, self._flushed_step,
                                     len(self._recorded_subs), tuple(sorted(self.dropped)),
                                     sum(self.write_errors.values()), self.admission.counts())

    def _status_tick(self) -> None:
        """Report a change of the matching or unreported progress even while nothing arrives."""
        matched = all(sub.get_publisher_count() > 0 for topic, sub in self._recorded_subs.items()
                      if topic.endswith("/move"))
        if matched != self._matched or self._unreported:
            self._matched = matched
            self._publish_status()

    def _discover(self) -> None:
        prefix = self.settings.namespace.rstrip("/") + "/"
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded_subs or topic in self.dropped or not types:
                continue
            if topic == self._own_status:
                continue
            if self._wanted is None and topics.is_view(topic, self.settings.namespace):
                continue  # a standard view of recorded data: recorded only if ``topics`` names it
            if (self._wanted is not None and topic not in self._wanted) or (
                self._wanted is None and not topic.startswith(prefix)
            ):
                continue
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue
            profile = adapted_qos(offered)
            self._subscribe(topic, types[0], profile, bag_qos(offered[0]))
            if topic in self._recorded_subs:
                self.get_logger().info(f"recording discovered topic {topic} ({types[0]})")

    def _tick(self) -> None:
        if not self.writer.closed:
            try:
                self.writer.tick()
            except OSError as exc:  # disk full...: logged, the node keeps running
                self.get_logger().error(f"cannot flush the bag: {exc}", throttle_duration_sec=10.0)
        limit = self.settings.max_duration_s
        if limit and time.monotonic() - self._started >= limit:
            self.get_logger().info(f"max_duration_s={limit} reached")
            self.finish(0)

    def close(self) -> None:
        if not self.writer.closed:
            self.writer.close()
            total = sum(self.counts.values())
            rejected = self.admission.counts()
            refused = "".join(f", {n} {reason}" for reason, n in sorted(rejected.items()))
            refused = f"; {sum(rejected.values())} rejected unread{refused}" if rejected else ""
            self.get_logger().info(
                f"bag {self.writer.path} closed: {total} messages on {len(self.counts)} topics{refused}")


def main(argv: list[str] | None = None) -> int:
    return main_for(RecorderNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
