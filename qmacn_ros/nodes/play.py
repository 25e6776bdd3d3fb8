"""``qmacn-play BAG [--rate R] [--topics T ...] [--clock [HZ]] [--standard-views [--profile P]]``: republish a
bag on its original timeline.

There is no ``ros2 bag play`` without ros2cli.  Each recorded message is published as the raw CDR
bytes that were recorded (``Publisher.publish(bytes)``), on its original topic and type, with the QoS
its publisher offered when it was recorded (reliability, durability, depth), at the times given by
:mod:`qmacn_ros.bag.timeline` (``rate`` 2 plays twice as fast).  An incomplete bag is played as far
as it could be read, with a warning. ``--clock [HZ]`` also publishes the bag's time on ``/clock`` (HZ times
a second, default 40, and before each message), as ``ros2 bag play --clock`` does: nodes started with
``use_sim_time`` follow the bag (a fleet bag recorded on simulated time plays 10 s per step at rate 1).
``--keys DIR`` (the run's key folder) leaves out every ``EpisodeMetrics`` the run's sim did not sign
(:mod:`qmacn_ros.bag.trusted`), each named on stderr. ``--standard-views`` also publishes what the sim
published beside its custom messages and the recorder does not record (``/tf``, ``/tf_static``, Odometry,
NavSatFix, BatteryState, the users' PoseArray; the markers if the bag lacks them), rebuilt from each
recorded state by the sim's own converters (:mod:`qmacn_ros.nodes.play_views`) with the profile
``--profile`` (default: the sim's default profile), and implies ``--clock`` (docs/recording.md "The
standard views from a bag").
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability

from qmacn_ros.bag.reader import BagContents, BagReadError, RawMessage, read_bag
from qmacn_ros.bag.timeline import PlaybackStats, Player, select, validate_rate
from qmacn_ros.bag.trusted import without_untrusted_metrics
from qmacn_ros.interface import topics as fleet_topics
from qmacn_ros.interface.metrics_auth import MetricsCheck
from qmacn_ros.nodes import qos as fleet_qos
from qmacn_ros.nodes.clock import ClockPublisher, steady_timer
from qmacn_ros.nodes.common import message_class

if TYPE_CHECKING:  # --standard-views loads the profile (and torch with it): only when asked for
    from qmacn_ros.bag.views import RecordedStates, StateDue
    from qmacn_ros.fleet.standard_views import StandardViews


def publisher_qos(offered: Sequence[object]) -> QoSProfile:
    """The QoS to republish with: the first recorded offered profile's depth and durability, reliable.

    Always reliable: a reliable writer serves reliable and best-effort readers alike, so a bag recorded
    when the state topics were best effort still reaches today's recorder, which reads them reliably.
    """
    if not offered:
        return QoSProfile(depth=10)
    qos = offered[0]
    transient = qos.durability == QosDurability.TRANSIENT_LOCAL
    return QoSProfile(
        depth=max(int(qos.depth), 1),
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


class BagPlayer:
    """Publishers for the selected topics of ``contents`` on ``node``, and the paced playback; with
    ``states`` and ``views``, also the standard views of every recorded state (:class:`ViewsReplay`)."""

    def __init__(
        self, node: Node, contents: BagContents, topics: Sequence[str] | None = None, rate: float = 1.0,
        clock_hz: float = 0.0, states: RecordedStates | None = None, views: StandardViews | None = None,
    ) -> None:
        self.node = node
        self.player: Player | None = None  # while playing
        self.clock: ClockPublisher | None = None  # --clock: the bag's time on /clock
        if clock_hz > 0:
            self.clock = ClockPublisher(node.create_publisher(
                message_class(fleet_topics.CLOCK.msgtype), fleet_topics.CLOCK.name(),
                fleet_qos.profile(fleet_topics.CLOCK.qos(0))))
            steady_timer(node, 1.0 / clock_hz, self._tick_clock)
        messages = select(contents.messages, topics)
        self.rate = validate_rate(rate)
        self.publishers = {}
        self.skipped: dict[str, str] = {}  # topic -> why it cannot be published here
        for topic in sorted({m.topic for m in messages}):
            info = contents.topics[topic]
            try:
                cls = message_class(info.msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                self.skipped[topic] = f"type {info.msgtype} not available: {exc}"
                node.get_logger().warning(f"not playing {topic}: {self.skipped[topic]}")
                continue
            self.publishers[topic] = node.create_publisher(cls, topic, publisher_qos(info.offered_qos))
        self.messages = [m for m in messages if m.topic in self.publishers]
        self.replay = None
        if states is not None and views is not None:
            from qmacn_ros.nodes.play_views import ViewsReplay

            self.replay = ViewsReplay(node, states, views)
        # the timeline: the messages, and each rebuilt state right after its last recorded message
        self.timeline: list[RawMessage | StateDue] = sorted(
            [*self.messages, *(states.states if self.replay is not None else ())],
            key=lambda entry: (entry.timestamp_ns, not isinstance(entry, RawMessage)))

    def wait_for_subscribers(self, spin: Callable[[float], None], timeout_s: float) -> bool:
        """Spin until every publisher (a rebuilt view's too, but ``/tf_static``) has a subscriber or
        ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        watched = [*self.publishers.values(), *(self.replay.watched() if self.replay is not None else ())]
        while any(p.get_subscription_count() == 0 for p in watched):
            if time.monotonic() > deadline:
                return False
            spin(0.05)
        return True

    def play(
        self, spin: Callable[[float], None], should_stop: Callable[[], bool] = lambda: False
    ) -> PlaybackStats:
        """Publish every message (and rebuilt state) when due, spinning ``spin(seconds)`` while waiting."""

        def emit(entry: RawMessage | StateDue) -> None:
            if self.clock is not None:  # the clock first (unless a tick passed it): none from the future
                self.clock.advance(entry.timestamp_ns)
            if isinstance(entry, RawMessage):
                self.publishers[entry.topic].publish(entry.data)
            else:
                self.replay.publish(entry)

        self.player = Player(self.timeline, self.rate, sleep=spin)
        try:
            return self.player.run(emit, should_stop)
        finally:
            self.player = None

    def _tick_clock(self) -> None:
        now = self.player.bag_time_ns() if self.player is not None else None
        if now is not None:
            self.clock.advance(now)


def _topic_list(values: list[str] | None) -> list[str] | None:
    if not values:
        return None
    return [t for v in values for t in v.split(",") if t]


def standard_views(contents: BagContents, profile: str) -> tuple[RecordedStates, StandardViews, list[str]]:
    """The recorded states of ``contents`` and the sim's view figures of ``profile`` (the sim's default
    when empty), with the notes to print; ValueError (a ConfigError naming the key for the profile) where
    the profile or the bag cannot give them."""
    from qmacn_ros.bag.views import RecordedStates
    from qmacn_ros.fleet.standard_views import StandardViews
    from qmacn_ros.interface.profile import load_config, resolve_profile
    from qmacn_ros.schema import load_yaml

    path = resolve_profile(profile)
    project = load_config(path)  # a missing file or a bad geodetic_origin: ConfigError naming the key
    notes = []
    if "geodetic_origin" not in load_yaml(path):
        o = project.geodetic_origin
        notes.append(f"{path} has no geodetic_origin: the fixes and earth -> map use the default origin "
                     f"({o.latitude_deg}, {o.longitude_deg}), as the sim did with this profile")
    states = RecordedStates(contents, project.env)
    if states.skipped:
        notes.append(f"{states.skipped} recorded states lack a UavState or their UserStates: left out")
    return states, StandardViews(project.env, project.geodetic_origin), notes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="qmacn-play", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path, help="rosbag2 directory (or one .mcap file)")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (> 0), default 1")
    parser.add_argument("--topics", nargs="+", help="only these topics (default: all)")
    parser.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0, metavar="HZ",
                        help="publish the bag's time on /clock, HZ times a second (default 40), like "
                             "ros2 bag play --clock")
    parser.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for every topic to have a subscriber before playing",
    )
    parser.add_argument("--keys", type=Path, metavar="DIR",
                        help="the run's key folder: leave out the EpisodeMetrics its sim did not sign")
    parser.add_argument(
        "--delay",
        type=float,
        default=0.5,
        metavar="S",
        help="seconds to let discovery settle before playing (default 0.5)",
    )
    parser.add_argument("--standard-views", action="store_true",
                        help="also publish /tf, /tf_static, Odometry, NavSatFix, BatteryState, the users' "
                             "PoseArray (and markers) rebuilt from the recorded states as the sim built "
                             "them; implies --clock")
    parser.add_argument("--profile", default="", metavar="PATH",
                        help="with --standard-views: the profile the fleet ran with (default: the sim's "
                             "default profile)")
    args, ros_args = parser.parse_known_args(sys.argv[1:] if argv is None else argv)
    try:
        validate_rate(args.rate)
        if not (math.isfinite(args.clock) and args.clock >= 0):
            raise ValueError(f"clock: must be a frequency >= 0 Hz, got {args.clock}")
        check = MetricsCheck.from_folder(args.keys) if args.keys is not None else None
        contents = read_bag(args.bag)
        if check is not None:
            contents, rejected = without_untrusted_metrics(contents, check.why_not)
            for line in rejected:
                print(f"qmacn-play: {line}", file=sys.stderr)
        topics = _topic_list(args.topics)
        select(contents.messages, topics)
        if args.profile and not args.standard_views:
            raise ValueError("--profile: only with --standard-views")
        states, views = None, None
        if args.standard_views:
            states, views, notes = standard_views(contents, args.profile)
            for line in notes:
                print(f"qmacn-play: {line}", file=sys.stderr)
            if args.clock == 0 and fleet_topics.CLOCK.name() not in contents.topics:
                args.clock = 40.0  # the views are stamped in the bag's sim time: sim-time viewers need it
    except (ValueError, BagReadError) as exc:
        print(f"qmacn-play: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ValueError) else 1
    if not contents.complete:
        print(
            "qmacn-play: warning: the bag is incomplete, playing what could be read:\n" + contents.report(),
            file=sys.stderr,
        )

    rclpy.init(args=["qmacn-play", *ros_args])
    node = Node("qmacn_play")
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def spin(seconds: float) -> None:
        executor.spin_once(timeout_sec=max(seconds, 0.0))

    try:
        player = BagPlayer(node, contents, topics, args.rate, clock_hz=args.clock, states=states, views=views)
        if args.wait_for_subscribers > 0 and not player.wait_for_subscribers(spin, args.wait_for_subscribers):
            node.get_logger().warning("not every topic has a subscriber; playing anyway")
        end = time.monotonic() + max(args.delay, 0.0)
        while time.monotonic() < end:
            spin(end - time.monotonic())
        stats = player.play(spin)
        rebuilt = player.replay
        node.get_logger().info(
            f"published {stats.published - (rebuilt.published if rebuilt else 0)} messages on "
            f"{len(player.publishers)} topics (max lag {stats.max_lag_s * 1e3:.1f} ms)"
            + (f"; standard views of {rebuilt.published} states on {len(rebuilt.pubs.rebuilt)} topics"
               if rebuilt else ""))
        # let reliable and transient-local data reach late readers before the publishers go away
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            spin(end - time.monotonic())
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
