"""What the sim spends on one junk move, step by step of its rejection order (#26 item 3; docs/fleet.md
"Bounded cost per message").

1. ``steps``: a junk move as ``qmacn_ros.nodes.attacker flood`` sends it (this run's stamp, a random
   tag), serialized as it arrives raw. Times, in µs of wall time (the fastest of 5 batches of 20 000;
   say the machine's load with the result): the peek at its key (``cdr.after_header``), the peek and
   ``Lockstep.check``, the whole admission of a move the screen refuses (``Admission.admits`` with the
   sim's screen: counted and dropped), then what a move the screen lets through costs on top: the layout
   check, rclpy's conversion and the HMAC over its signed bytes.
2. ``flood``: a publisher process sends junk moves at ``--rate`` for ``--seconds`` to a receiver process
   subscribed with ``nodes/admitted.py`` ``subscribe`` (the move QoS and reader depth, a screen that
   refuses every one), on the EventsExecutor and on the single-threaded executor, each with the drain
   (``DRAIN_MAX``) and without (one message per callback). Reports what was sent and taken and the
   receiver's CPU seconds (user + system, all its threads: DDS included) per message.

    python bench/move_screen_cost.py [--rate 20000] [--seconds 5] [--no-flood]   (after env.sh)

Prints a table and writes ``bench/results/move_screen_cost.json``.
"""

from __future__ import annotations

import argparse
import array
import json
import multiprocessing as mp
import os
import resource
import sys
import time
import timeit
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this tree's qmacn_ros, not an installed copy
RESULTS = ROOT / "bench" / "results" / "move_screen_cost.json"

from qmacn_msgs.msg import Move  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from qmacn_ros.fleet import signing  # noqa: E402
from qmacn_ros.fleet.admission import Admission  # noqa: E402
from qmacn_ros.fleet.freshness import STAMP_BYTES  # noqa: E402
from qmacn_ros.fleet.lockstep import Lockstep  # noqa: E402
from qmacn_ros.interface import topics  # noqa: E402
from qmacn_ros.interface.cdr import after_header, check  # noqa: E402
from qmacn_ros.interface.message_limits import MOVE_KEY, Sizes, topic_limit  # noqa: E402
from qmacn_ros.nodes.sim_node import SimNode  # noqa: E402

N, BATCHES = 20_000, 5
DOMAIN = 223


def _us(fn) -> float:
    return min(timeit.repeat(fn, number=N, repeat=BATCHES)) / N * 1e6


def steps() -> dict:
    junk = Move(episode=1, step=7, uav_id=0, action=0, action_probabilities=array.array("f", [0.2] * 5),
                signature=os.urandom(STAMP_BYTES + signing.HMAC_BYTES))
    data = serialize_message(junk)
    limit = topic_limit(topics.MOVE, Sizes(4, 7, 64, 5))
    lockstep = Lockstep(4, 5, 1.0)
    lockstep.open(1, 7, [True] * 4, 0.0)
    lockstep.offer(0, 1, 7, 1, 0)  # UAV 0's genuine move is in: the junk is a duplicate
    sim = SimpleNamespace(loop=SimpleNamespace(lockstep=lockstep))

    def screen(raw):
        return SimNode._refused_move(sim, raw)

    gate, key, msg = Admission(None), os.urandom(32), deserialize_message(data, Move)
    fresh, tag = bytes(msg.signature)[:STAMP_BYTES], bytes(msg.signature)[STAMP_BYTES:]
    return {
        "peek at the key (cdr.after_header)": _us(lambda: after_header(data, MOVE_KEY)),
        "peek + Lockstep.check (the sim's screen)": _us(lambda: screen(data)),
        "refused by the screen: Admission.admits, counted": _us(
            lambda: gate.admits("/fleet/uav_0/move", data, limit, None, screen)),
        "let through: the layout check (cdr.check)": _us(
            lambda: check(data, limit.layout, limit.limits, limit.max_bytes)),
        "let through: rclpy conversion": _us(lambda: deserialize_message(data, Move)),
        "let through: HMAC over the signed bytes": _us(
            lambda: signing.hmac_ok(key, signing.move_bytes(msg, fresh), tag)),
    }


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _receiver(kind: str, drain_max: int, ready, done, queue) -> None:
    os.environ["ROS_DOMAIN_ID"] = str(DOMAIN)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    from qmacn_ros.nodes import admitted
    from qmacn_ros.nodes.common import FleetNode

    admitted.DRAIN_MAX = drain_max  # 0: one message per callback, as before the drain
    rclpy.init()
    node = FleetNode("receiver")
    node.executor_kind = kind
    gate = Admission(None)
    admitted.subscribe(node, gate, topics.MOVE, Sizes(4, 7, 64, 5), lambda msg: None, 0,
                       screen=lambda data: "duplicate_move")
    executor = EventsExecutor() if kind == "events" else SingleThreadedExecutor()
    executor.add_node(node)
    ready.set()
    start, end = _cpu(), None
    while end is None or time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if end is None and done.is_set():
            end = time.monotonic() + 1.0  # what is still queued
    queue.put({"executor": kind, "drain_max": drain_max, "cpu_s": _cpu() - start,
               "taken": sum(gate.counts().values())})
    rclpy.shutdown()


def _flooder(rate: float, seconds: float, ready, done, queue) -> None:
    os.environ["ROS_DOMAIN_ID"] = str(DOMAIN)
    import rclpy

    from qmacn_ros.nodes import qos

    rclpy.init()
    node = rclpy.create_node("flooder")
    pub = node.create_publisher(Move, topics.MOVE.name(0), qos.move_qos())
    msg = Move(signature=os.urandom(STAMP_BYTES + signing.HMAC_BYTES))
    ready.wait()
    while pub.get_subscription_count() == 0:
        time.sleep(0.01)
    time.sleep(0.5)
    start, sent = time.monotonic(), 0
    while (elapsed := time.monotonic() - start) < seconds:
        for _ in range(max(int(rate * elapsed) - sent, 0)):
            pub.publish(msg)
            sent += 1
        time.sleep(0.0005)
    done.set()
    queue.put({"sent": sent, "rate": sent / seconds})
    rclpy.shutdown()


def flood(rate: float, seconds: float) -> list[dict]:
    ctx, rows = mp.get_context("spawn"), []
    for kind, drain_max in (("events", 256), ("events", 0), ("single_threaded", 256),
                            ("single_threaded", 0)):
        ready, done, queue = ctx.Event(), ctx.Event(), ctx.Queue()
        procs = [ctx.Process(target=_receiver, args=(kind, drain_max, ready, done, queue)),
                 ctx.Process(target=_flooder, args=(rate, seconds, ready, done, queue))]
        for proc in procs:
            proc.start()
        row = {**queue.get(timeout=120), **queue.get(timeout=120)}
        for proc in procs:
            proc.join()
        row["us_cpu_per_message_sent"] = row["cpu_s"] / max(row["sent"], 1) * 1e6
        rows.append(row)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rate", type=float, default=20000.0, help="junk moves/s (default 20000)")
    parser.add_argument("--seconds", type=float, default=5.0, help="flood duration (default 5)")
    parser.add_argument("--no-flood", action="store_true", help="only the steps")
    args = parser.parse_args()
    if not (args.rate > 0 and args.seconds > 0):
        parser.error("--rate and --seconds must be > 0")
    rows = steps()
    for name, us in rows.items():
        print(f"{name:<52} {us:7.2f} µs")
    floods = [] if args.no_flood else flood(args.rate, args.seconds)
    for r in floods:
        print(f"flood {r['executor']:<16} drain {r['drain_max']:>3}: sent {r['sent']} ({r['rate']:.0f}/s), "
              f"taken {r['taken']}, receiver {r['us_cpu_per_message_sent']:.1f} µs CPU per message")
    load = os.getloadavg()
    print(f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"us_per_message": rows, "flood": floods, "load_average": load},
                                  indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
