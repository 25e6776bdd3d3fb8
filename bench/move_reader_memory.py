"""What the sim's move readers' depth (``interface/topics.py`` MOVE_READER_DEPTH) costs in memory (#26).

For each fleet size M and reader depth D: one process holds the sim's M move subscriptions (raw, the
table's QoS with reader depth D, as ``nodes/admitted.py`` makes them) and nothing else; its RSS is read
from ``/proc`` at three points: before the subscriptions, once every one matched a publisher of a second
process, and once that process has sent D moves (of the largest size the sim admits, 412 bytes) on every
topic while the reader process takes nothing (its histories as full as a flood leaves them). Then it
takes what it holds and reports the count. Each (M, D) runs on its own ROS_DOMAIN_ID (LOCALHOST
discovery). Prints a table, writes bench/results/move_reader_memory.json.
Usage: python bench/move_reader_memory.py [--uavs 4,64] [--depths 256,4096] (after ``source scripts/env.sh``)
"""

from __future__ import annotations

import argparse
import array
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "move_reader_memory.json"
PAGE = os.sysconf("SC_PAGE_SIZE")
MAX_SIGNATURE = 80
ACTIONS = 5


def _rss_mib() -> float:
    return int(Path("/proc/self/statm").read_text().split()[1]) * PAGE / 2**20


def _wait(what, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not what():
        if time.monotonic() > end:
            raise TimeoutError("timed out")
        time.sleep(0.05)


def reader(m: int, depth: int) -> None:
    """The reader process: prints one JSON line of RSS readings; the publisher is told by stdin/stdout."""
    import rclpy
    from qmacn_msgs.msg import Move

    from qmacn_ros.interface import topics
    from qmacn_ros.nodes import qos

    rclpy.init()
    node = rclpy.create_node("move_reader_memory")
    result = {"uavs": m, "depth": depth, "rss_mib_before": _rss_mib()}
    offered = topics.MOVE.qos(m)
    subs = [node.create_subscription(Move, topics.MOVE.name(u), lambda _: None,
                                     qos.profile(offered.reader(depth)), raw=True) for u in range(m)]
    _wait(lambda: all(s.get_publisher_count() > 0 for s in subs))
    time.sleep(1.0)
    result["rss_mib_matched"] = _rss_mib()
    print("matched", flush=True)
    sys.stdin.readline()  # the publisher has sent its moves
    time.sleep(2.0)
    result["rss_mib_full"] = _rss_mib()
    held = 0
    for s in subs:
        with s.handle:
            while s.handle.take_message(s.msg_type, s.raw) is not None:
                held += 1
    result["held_per_reader"] = held / m
    print(json.dumps(result), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def publisher(m: int, depth: int) -> None:
    """The publisher process: one writer per move topic; sends ``depth`` moves on each when told."""
    import rclpy
    from qmacn_msgs.msg import Move

    from qmacn_ros.interface import topics
    from qmacn_ros.nodes import qos

    rclpy.init()
    node = rclpy.create_node("move_flood")
    offered = topics.MOVE.qos(m)
    pubs = [node.create_publisher(Move, topics.MOVE.name(u), qos.profile(offered)) for u in range(m)]
    msg = Move(action_probabilities=array.array("f", [0.2] * ACTIONS), signature=bytes(MAX_SIGNATURE))
    msg.header.frame_id = "f" * 256
    print("up", flush=True)
    sys.stdin.readline()
    for pub in pubs:
        for step in range(depth):
            msg.step = step
            pub.publish(msg)
    time.sleep(1.0)
    print("sent", flush=True)
    sys.stdin.readline()
    node.destroy_node()
    rclpy.shutdown()


def row(m: int, depth: int, domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    args = [sys.executable, __file__, "--uavs", str(m), "--depths", str(depth)]
    pub = subprocess.Popen([*args, "--role", "publisher"], env=env, stdin=subprocess.PIPE,
                           stdout=subprocess.PIPE, text=True)
    sub = subprocess.Popen([*args, "--role", "reader"], env=env, stdin=subprocess.PIPE,
                           stdout=subprocess.PIPE, text=True)
    try:
        assert pub.stdout.readline().strip() == "up"
        assert sub.stdout.readline().strip() == "matched"
        pub.stdin.write("go\n")
        pub.stdin.flush()
        assert pub.stdout.readline().strip() == "sent"
        sub.stdin.write("go\n")
        sub.stdin.flush()
        result = json.loads(sub.stdout.readline())
        pub.stdin.write("stop\n")
        pub.stdin.flush()
        return result
    finally:
        for p in (sub, pub):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uavs", default="4,64", help="fleet sizes, comma-separated (default 4,64)")
    parser.add_argument("--depths", default="256,4096", help="reader depths, comma-separated")
    parser.add_argument("--role", choices=("reader", "publisher"), default=None, help=argparse.SUPPRESS)
    a = parser.parse_args()
    sizes, depths = [int(x) for x in a.uavs.split(",")], [int(x) for x in a.depths.split(",")]
    if a.role == "reader":
        reader(sizes[0], depths[0])
        return 0
    if a.role == "publisher":
        publisher(sizes[0], depths[0])
        return 0
    rows = []
    for i, (m, depth) in enumerate((m, d) for m in sizes for d in depths):
        rows.append(row(m, depth, 170 + i))
        r = rows[-1]
        print(f"M={m:3d} depth={depth:5d}: RSS {r['rss_mib_before']:.1f} MiB before, "
              f"{r['rss_mib_matched']:.1f} matched, {r['rss_mib_full']:.1f} full "
              f"({r['held_per_reader']:.0f} held per reader)", flush=True)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"rows": rows, "load_average": os.getloadavg()}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
