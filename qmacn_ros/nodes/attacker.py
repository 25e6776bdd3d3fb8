"""``python -m qmacn_ros.nodes.attacker``: a keyless participant on the fleet's domain (#26 item 4).

It holds none of the fleet's keys and does what anyone on the domain can (docs/fleet.md "Threat model"):

* ``flood --uav M --rate R``: junk moves on ``uav_<M>/move`` at R messages/s (``unlimited``: as fast as
  it can publish). Each claims the step the sim last opened for UAV M, with that observation's run/boot
  stamp and a random tag, so the sim must compute an HMAC before it can reject it (the costliest junk a
  keyless sender can make).
* ``forge-metrics``: for the first genuine ``EpisodeMetrics`` it sees, ``--count`` forged copies of it
  with NaN rewards and no signature (what made a run's analysis fail before #26 item 2).

It runs until SIGINT or SIGTERM (or ``--duration`` seconds), prints ``attacker up`` once its publisher
matched a reader, and with ``--out FILE`` writes what it sent as JSON on exit. Usage errors exit 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from qmacn_msgs.msg import EpisodeMetrics, Move, Observation
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from qmacn_ros.fleet.freshness import STAMP_BYTES
from qmacn_ros.fleet.signing import HMAC_BYTES
from qmacn_ros.interface import topics
from qmacn_ros.nodes import qos

MAX_RATE = 10_000_000  # messages/s: above this ``unlimited`` is meant
BURST_S = 0.05  # a paced flood catches up at most this much time in one burst (after being descheduled)
UNLIMITED_BATCH = 200  # messages published between two looks at the subscriptions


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
    return p


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if args.mode == "flood" and not 0 <= args.uav < 256:
        p.error(f"--uav must be a UAV id in 0..255, got {args.uav}")
    if args.out is not None and not args.out.parent.is_dir():
        p.error(f"--out: no such folder {args.out.parent}")
    stop = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    node = rclpy.create_node("attacker")
    attack = Flood(node, args.uav, args.rate) if args.mode == "flood" else ForgeMetrics(node, args.count)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop and not attack.ready():
        executor.spin_once(timeout_sec=0.05)
    if not stop:
        print("attacker up", flush=True)
    start = time.monotonic()
    elapsed = 0.0
    while not stop and not (args.duration and elapsed >= args.duration):
        executor.spin_once(timeout_sec=0.0005 if args.mode == "flood" else 0.05)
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
