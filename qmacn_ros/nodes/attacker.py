"""``python -m qmacn_ros.nodes.attacker``: a keyless participant on the fleet's domain (#26 item 4).

It holds none of the fleet's keys and does what anyone on the domain can (docs/fleet.md "Threat model"):

* ``flood --uav M --rate R``: junk moves on ``uav_<M>/move`` at R messages/s (``unlimited``: as fast as
  it can publish). Each claims the step the sim last opened for UAV M, with that observation's run/boot
  stamp and a random tag, so the sim must compute an HMAC to reject one that arrives while UAV M's move
  of that step is missing (the costliest junk a keyless sender can make); later ones it refuses by
  their key (docs/fleet.md "Bounded cost per message").
* ``forge-metrics``: for the first genuine ``EpisodeMetrics`` it sees, ``--count`` forged copies of it
  with NaN rewards and no signature (what made a run's analysis fail before #26 item 2).
* ``replay [--uavs M] [--delay S] [--from-bag BAG]``: every genuine message it captures on the fleet's
  signed control topics (observations, moves, experiences, actor parameters, the agents', learner's and
  recorder's statuses) published again unchanged (the same CDR bytes), ``--delay`` seconds later and
  again at the next episode boundary (the sim's first observation of a new episode), so episode 0's
  step-0 messages and the version-0 statuses come back mid-run. With ``--from-bag``, also an earlier
  run's signed control messages from its bag (read without ROS, :mod:`qmacn_ros.bag.reader`): each
  per-step one ``--delay`` s after the live run's message of the same topic, episode and step, the
  parameters and statuses at every episode boundary.

It runs until SIGINT or SIGTERM (or ``--duration`` seconds), prints ``attacker up`` once its publisher
matched a reader (``replay``: once it subscribes), and with ``--out FILE`` writes what it sent as JSON on
exit (``replay``: captured, re-sent and sent from the bag, per topic). Usage errors exit 2.
"""

from __future__ import annotations

import argparse
import heapq
import itertools
import json
import math
import os
import signal
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from qmacn_msgs.msg import ActorParameters, EpisodeMetrics, Experience, Move, Observation
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.bag.reader import BagReadError, RawMessage, read_bag
from qmacn_ros.fleet.freshness import STAMP_BYTES
from qmacn_ros.fleet.signing import HMAC_BYTES
from qmacn_ros.interface import topics
from qmacn_ros.interface.cdr import header_episode_step
from qmacn_ros.nodes import qos

MAX_RATE = 10_000_000  # messages/s: above this ``unlimited`` is meant
BURST_S = 0.05  # a paced flood catches up at most this much time in one burst (after being descheduled)
UNLIMITED_BATCH = 200  # messages published between two looks at the subscriptions
# the signed control topics a replay captures and sends again, and their message classes
REPLAYED = {topics.OBSERVATION: Observation, topics.MOVE: Move, topics.EXPERIENCE: Experience,
            topics.ACTOR_PARAMETERS: ActorParameters, topics.AGENT_STATUS: UInt64MultiArray,
            topics.LEARNER_STATUS: UInt64MultiArray, topics.RECORDER_STATUS: UInt64MultiArray}
SPIN_S = {"flood": 0.0005, "forge-metrics": 0.05, "replay": 0.01}  # longest wait between two act()s
PER_STEP = (topics.OBSERVATION, topics.MOVE, topics.EXPERIENCE)  # Header, episode, step first


class Pacer:
    """How many messages are due at ``elapsed`` seconds to keep ``rate`` a second (None: unlimited)."""

    def __init__(self, rate: float | None) -> None:
        self.rate, self.sent, self._behind_s = rate, 0, 0.0

    def due(self, elapsed: float) -> int:
        if self.rate is None:
            return UNLIMITED_BATCH
        target = self.rate * (elapsed - self._behind_s)
        if target - self.sent > self.rate * BURST_S:  # too far behind: give up the backlog, not the rate
            self._behind_s = elapsed - (self.sent + self.rate * BURST_S) / self.rate
            target = self.sent + self.rate * BURST_S
        return max(0, math.floor(target) - self.sent)


def parse_rate(text: str) -> float | None:
    """``unlimited`` -> None, else a rate in messages/s in (0, MAX_RATE]; argparse.ArgumentTypeError."""
    if text == "unlimited":
        return None
    try:
        rate = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be messages/s or 'unlimited', got {text!r}") from None
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE):
        raise argparse.ArgumentTypeError(f"must be in (0, {MAX_RATE}] messages/s or 'unlimited', "
                                         f"got {text!r}")
    return rate


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be >= 0 seconds, got {text!r}")
    return value


def _count(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return int(text)


class Flood:
    """Junk moves for UAV ``uav`` on ``node``, paced by :class:`Pacer`."""

    def __init__(self, node: Node, uav: int, rate: float | None) -> None:
        self.pub = node.create_publisher(Move, topics.MOVE.name(uav), qos.move_qos())
        node.create_subscription(Observation, topics.OBSERVATION.name(uav), self._on_observation,
                                 qos.observation_qos())
        self.msg = Move(uav_id=uav, action=0, signature=bytes(STAMP_BYTES + HMAC_BYTES))
        self.pacer, self.observations = Pacer(rate), 0
        self.report: dict[str, Any] = {"mode": "flood", "uav": uav, "target_rate": rate}

    def _on_observation(self, obs: Observation) -> None:
        self.observations += 1
        self.msg.episode, self.msg.step = obs.episode, obs.step
        fresh = bytes(obs.signature)[:STAMP_BYTES].ljust(STAMP_BYTES, b"\0")  # this run's, the sim's boot
        self.msg.signature = fresh + os.urandom(HMAC_BYTES)

    def ready(self) -> bool:
        return self.pub.get_subscription_count() > 0

    def act(self, elapsed: float) -> None:
        for _ in range(self.pacer.due(elapsed)):
            self.pub.publish(self.msg)
            self.pacer.sent += 1

    def finish(self, elapsed: float) -> dict[str, Any]:
        return {**self.report, "sent": self.pacer.sent, "flood_s": elapsed,
                "observations_seen": self.observations,
                "rate": self.pacer.sent / elapsed if elapsed > 0 else 0.0}


class ForgeMetrics:
    """Forged, unsigned copies (NaN rewards) of the first genuine ``EpisodeMetrics`` seen."""

    def __init__(self, node: Node, count: int) -> None:
        row = topics.EPISODE_METRICS
        self.pub = node.create_publisher(EpisodeMetrics, row.name(), qos.profile(row.qos(0)))
        node.create_subscription(EpisodeMetrics, row.name(), self._on_metrics, qos.profile(row.qos(0)))
        self.count, self.forged, self.genuine, self.episodes = count, 0, 0, []

    def _on_metrics(self, msg: EpisodeMetrics) -> None:
        if not msg.signature:  # its own
            return
        self.genuine += 1
        if self.forged:
            return
        msg.signature, msg.total_reward, msg.mean_overlap = b"", math.nan, math.nan
        for _ in range(self.count):
            self.pub.publish(msg)
            self.forged += 1
        self.episodes.append(int(msg.episode))

    def ready(self) -> bool:
        return self.pub.get_subscription_count() > 0

    def act(self, elapsed: float) -> None:
        del elapsed  # it answers the sim's metrics only

    def finish(self, elapsed: float) -> dict[str, Any]:
        return {"mode": "forge-metrics", "forged": self.forged, "genuine_seen": self.genuine,
                "episodes": self.episodes, "run_s": elapsed}


class Replay:
    """Genuine signed messages sent again unchanged: each ``delay_s`` after it was captured and again at
    the next episode boundary; ``earlier`` (an earlier run's bag) in step with the live run.

    A publisher is made for a topic only once a genuine message on it was captured, so the attacker is
    never the first publisher the sim's start-up sees on an agent's or the learner's topic. Its own
    replays come back to its subscriptions; the bytes it has seen (and the bag's) are not captured again.
    """

    def __init__(self, node: Node, n_uavs: int, delay_s: float, earlier: Sequence[RawMessage] = ()) -> None:
        self.node, self.delay_s = node, delay_s
        self.rows = {name: (row, q) for name, (row, q) in topics.fleet_topics(n_uavs).items()
                     if row in REPLAYED}
        self.pubs: dict[str, Any] = {}
        self.queue: list[tuple[float, int, str, bytes, Counter]] = []  # heap: due, seq, topic, data, count
        self._seq = itertools.count()
        self.episode, self.boundaries, self.since_boundary = -1, 0, []
        self.captured, self.resent, self.from_bag = Counter(), Counter(), Counter()
        self.seen = {m.data for m in earlier}
        self.bag_steps: dict[tuple[str, int, int], list[bytes]] = defaultdict(list)
        self.bag_other: list[tuple[str, bytes]] = []  # parameters and statuses: at every boundary
        for m in earlier:
            key = self._step_of(m.topic, m.data)
            if key is not None:
                self.bag_steps[(m.topic, *key)].append(m.data)
            else:
                self.bag_other.append((m.topic, m.data))
        self.bag_messages = len(earlier)
        for name, (row, q) in self.rows.items():
            node.create_subscription(REPLAYED[row], name, lambda data, t=name: self._on_message(t, data),
                                     qos.profile(q.reader()), raw=True)

    def _step_of(self, topic: str, data: bytes) -> tuple[int, int] | None:
        """``(episode, step)`` of a per-step message, else None (also for bytes that are not one)."""
        if self.rows[topic][0] not in PER_STEP:
            return None
        try:
            return header_episode_step(data)
        except ValueError:
            return None

    def _later(self, due: float, topic: str, data: bytes, counter: Counter) -> None:
        heapq.heappush(self.queue, (due, next(self._seq), topic, data, counter))

    def _on_message(self, topic: str, data: bytes) -> None:
        if data in self.seen:  # its own replay, or the bag's
            return
        self.seen.add(data)
        self.captured[topic] += 1
        if topic not in self.pubs:
            self.pubs[topic] = self.node.create_publisher(REPLAYED[self.rows[topic][0]], topic,
                                                          qos.profile(self.rows[topic][1]))
        now = time.monotonic()
        self._later(now + self.delay_s, topic, data, self.resent)
        key = self._step_of(topic, data)
        if key is not None:
            for old in self.bag_steps.pop((topic, *key), []):
                self._later(now + self.delay_s, topic, old, self.from_bag)
            if self.rows[topic][0] is topics.OBSERVATION and key[0] > self.episode:
                self._boundary(now, key[0])
        self.since_boundary.append((topic, data))

    def _boundary(self, now: float, episode: int) -> None:
        """The sim opened ``episode``: what was captured since the last boundary again, and the bag's
        parameters and statuses."""
        for topic, data in self.since_boundary:
            self._later(now, topic, data, self.resent)
        for topic, data in self.bag_other:
            if topic in self.pubs:
                self._later(now, topic, data, self.from_bag)
        self.since_boundary, self.episode = [], episode
        self.boundaries += 1

    def ready(self) -> bool:
        return True  # it only answers what it captures

    def act(self, elapsed: float) -> None:
        del elapsed
        now = time.monotonic()
        while self.queue and self.queue[0][0] <= now:
            _, _, topic, data, counter = heapq.heappop(self.queue)
            self.pubs[topic].publish(data)  # the captured CDR bytes, unchanged
            counter[topic] += 1

    def finish(self, elapsed: float) -> dict[str, Any]:
        return {"mode": "replay", "delay_s": self.delay_s, "boundaries": self.boundaries,
                "captured": dict(sorted(self.captured.items())), "resent": dict(sorted(self.resent.items())),
                "from_bag": dict(sorted(self.from_bag.items())), "resent_total": self.resent.total(),
                "from_bag_total": self.from_bag.total(), "bag_messages": self.bag_messages,
                "not_yet_sent": len(self.queue), "run_s": elapsed}


def earlier_run(bag: Path, n_uavs: int) -> list[RawMessage]:
    """The signed control messages of the bag at ``bag`` (BagReadError if unreadable)."""
    names = [name for name, (row, _) in topics.fleet_topics(n_uavs).items() if row in REPLAYED]
    contents = read_bag(bag, topics=names)
    return [m for m in contents.messages if m.msgtype == topics.lookup(m.topic)[0].msgtype]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m qmacn_ros.nodes.attacker",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, help="write what was sent here (JSON) on exit")
    p.add_argument("--duration", type=_non_negative, default=0.0, metavar="S",
                   help="stop after S seconds of attack (default 0: until SIGINT/SIGTERM)")
    sub = p.add_subparsers(dest="mode", required=True)
    flood = sub.add_parser("flood", help="junk moves on one UAV's move topic")
    flood.add_argument("--uav", type=int, default=0, help="the UAV whose move topic to flood (default 0)")
    flood.add_argument("--rate", type=parse_rate, required=True,
                       help="messages/s, e.g. 5000 or 20000, or 'unlimited'")
    forge = sub.add_parser("forge-metrics", help="forged unsigned EpisodeMetrics")
    forge.add_argument("--count", type=_count, default=1, help="forged copies to publish (default 1)")
    replay = sub.add_parser("replay", help="genuine signed messages again, unchanged")
    replay.add_argument("--uavs", type=_count, default=4, help="the fleet's UAVs (default 4, fleet.sh's)")
    replay.add_argument("--delay", type=_non_negative, default=0.5, metavar="S",
                        help="send each captured message again after S seconds (default 0.5)")
    replay.add_argument("--from-bag", type=Path, metavar="BAG",
                        help="also an earlier run's signed control messages from its bag")
    return p


def _earlier(p: argparse.ArgumentParser, args: argparse.Namespace) -> list[RawMessage]:
    """``--from-bag``'s messages (none without it); a bag without any is a usage error."""
    if args.mode != "replay" or args.from_bag is None:
        return []
    if not args.from_bag.exists():
        p.error(f"--from-bag: no such bag {args.from_bag}")
    try:
        earlier = earlier_run(args.from_bag, args.uavs)
    except BagReadError as exc:
        p.error(f"--from-bag: {exc}")
    if not earlier:
        p.error(f"--from-bag: no signed control messages of {args.uavs} UAVs in {args.from_bag}")
    return earlier


def _attack(args: argparse.Namespace, node: Node, earlier: list[RawMessage]) -> Any:
    if args.mode == "flood":
        return Flood(node, args.uav, args.rate)
    if args.mode == "forge-metrics":
        return ForgeMetrics(node, args.count)
    return Replay(node, args.uavs, args.delay, earlier)


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if args.mode == "flood" and not 0 <= args.uav < 256:
        p.error(f"--uav must be a UAV id in 0..255, got {args.uav}")
    if args.mode == "replay" and args.uavs > 256:
        p.error(f"--uavs must be in 1..256, got {args.uavs}")
    if args.out is not None and not args.out.parent.is_dir():
        p.error(f"--out: no such folder {args.out.parent}")
    earlier = _earlier(p, args)
    stop = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    node = rclpy.create_node("attacker")
    attack = _attack(args, node, earlier)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop and not attack.ready():
        executor.spin_once(timeout_sec=0.05)
    if not stop:
        print("attacker up", flush=True)
    start = time.monotonic()
    elapsed = 0.0
    while not stop and not (args.duration and elapsed >= args.duration):
        executor.spin_once(timeout_sec=SPIN_S[args.mode])
        elapsed = time.monotonic() - start
        attack.act(elapsed)
    report = attack.finish(time.monotonic() - start)
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=2))
    print(json.dumps(report), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
