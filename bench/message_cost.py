"""What one message costs a fleet node before any trust (#26 item 3; docs/fleet.md "Bounded cost per
message").

1. ``convert`` vs ``check``: CPU time to deserialize (rclpy) the issue's oversized messages, a 1.6 MB
   status array and a parameter packet with 100 000 names, against the raw size and shape check that now
   rejects them (:class:`qmacn_ros.fleet.admission.Admission`), and both for a genuine move. The fastest
   of several repetitions.
2. ``recorder``: the recorder's check (:mod:`qmacn_ros.fleet.recorded_limits`, the default profile)
   of a genuine message of every topic it checks and of the two oversized ones, beside what writing the
   message to a bag costs (``BagWriter.write`` and a flush, zstd: what the check spares for a rejected
   one, or adds to for an admitted one). The fastest of several repetitions.
3. ``flood``: a keyless publisher sends junk moves as fast as it can for ``--seconds`` to a receiver
   process subscribed reliably (depth 256) that either never takes them (``idle``: only the DDS
   threads and the kernel work), takes them raw and checks them (``raw_check``, the nodes' path), or
   lets rclpy convert them (``converted``, the path before). Reports messages sent and the receiver's CPU
   seconds (user + system, all its threads) per message.

    python bench/message_cost.py [--seconds 4] [--no-flood]      (after ``source scripts/env.sh``)

``--no-flood`` keeps the results file's flood rows (``flood_from_an_earlier_run``).

Prints a table and writes ``bench/results/message_cost.json``.
"""

from __future__ import annotations

import argparse
import array
import json
import multiprocessing as mp
import os
import resource
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "message_cost.json"
DOMAIN = 222


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _best(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def convert_vs_check() -> dict:
    from qmacn_msgs.msg import ActorParameters, Move
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import UInt64MultiArray

    from qmacn_ros.fleet.admission import Admission
    from qmacn_ros.interface import topics
    from qmacn_ros.interface.message_limits import Sizes, topic_limit
    from qmacn_ros.interface.parameters import Layout

    sizes = Sizes(4, 7, 200, 5, Layout(("w",), ((36,),)))
    gate = Admission(None)
    cases = {
        "status array 1.6 MB": (topics.AGENT_STATUS, UInt64MultiArray,
                                UInt64MultiArray(data=array.array("Q", range(200_000)))),
        "parameters, 100 000 names": (topics.ACTOR_PARAMETERS, ActorParameters,
                                      ActorParameters(names=[f"t{i}" for i in range(100_000)])),
        "genuine move": (topics.MOVE, Move, Move(action_probabilities=array.array("f", [0.2] * 5),
                                                 signature=bytes(48))),
    }
    out = {}
    for name, (row, cls, msg) in cases.items():
        data = serialize_message(msg)
        limit = topic_limit(row, sizes)
        convert = _best(lambda data=data, cls=cls: deserialize_message(data, cls))
        check = _best(lambda data=data, row=row, limit=limit: gate.admits(row.relative, data, limit))
        out[name] = {"bytes": len(data), "convert_ms": convert * 1e3, "check_ms": check * 1e3,
                     "admitted": gate.admits(row.relative, data, limit)}
    return out


def _recorder_messages() -> dict:
    """A genuine message of every topic the recorder checks (the default profile's sizes), and the two
    oversized ones, with their topics."""
    import numpy as np
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from qmacn_msgs.msg import (
        ActorParameters,
        EpisodeMetrics,
        Experience,
        Move,
        Observation,
        UavState,
        UserStates,
    )
    from std_msgs.msg import UInt64MultiArray

    from qmacn_ros.fleet.packing import pack
    from qmacn_ros.interface import topics
    from qmacn_ros.interface.profile import resolve_profile
    from qmacn_ros.interface.scale import load_scaled
    from qmacn_ros.learning.algorithms import NetworkSizes, build_actor
    from qmacn_ros.nodes.convert import parameters_msg
    from qmacn_ros.nodes.markers import fleet_markers

    project = load_scaled(resolve_profile(""))
    env = project.env
    m, n, obs, state = env.world.n_uavs, env.world.n_users, env.obs_dim, env.state_dim
    f32 = lambda k: array.array("f", [0.5] * k)  # noqa: E731
    f64 = lambda k: array.array("d", [0.5] * k)  # noqa: E731
    sig = bytes(48)
    actor = build_actor("qmacn", project.actor, project.critic, project.training,
                        NetworkSizes(m, obs, state, 5), 0, 0)
    return {
        "genuine UavState": (topics.UAV_STATES.name(), UavState(alive=True)),
        "genuine UserStates": (topics.USERS.name(), UserStates(
            positions=[Point()] * n, traffic_class=bytes(n), requested_rate_mbps=f64(n),
            serving_uav=array.array("h", [0] * n), achieved_rate_mbps=f64(n), shannon_rate_mbps=f64(n),
            sinr_db=f64(n), qos=f64(n))),
        "genuine Observation": (topics.OBSERVATION.name(0), Observation(values=f32(obs), signature=sig)),
        "genuine Move": (topics.MOVE.name(0), Move(action_probabilities=f32(5), signature=sig)),
        "genuine Experience": (topics.EXPERIENCE.name(), Experience(
            state=f32(state), observations=f32(m * obs), actions=bytes(m), next_state=f32(state),
            next_observations=f32(m * obs), signature=sig)),
        "genuine EpisodeMetrics": (topics.EPISODE_METRICS.name(), EpisodeMetrics(
            mode="training", energy_consumed_j=f64(m), final_residual_j=f64(m), signature=sig)),
        "genuine MarkerArray": (topics.MARKERS.name(), fleet_markers(
            Time(), np.ones((m, 2)), np.full(m, 100.0), np.ones(m, bool), np.ones((n, 2)), np.zeros(n),
            250.0)),
        "genuine ActorParameters": (topics.ACTOR_PARAMETERS.name(),
                                    parameters_msg(Time(), pack(actor, 0, 1))),
        "status array 1.6 MB": (topics.LEARNER_STATUS.name(),
                                UInt64MultiArray(data=array.array("Q", range(200_000)))),
        "parameters, 100 000 names": (topics.ACTOR_PARAMETERS.name(),
                                      ActorParameters(names=[f"t{i}" for i in range(100_000)])),
    }, project


def recorder_check() -> dict:
    import tempfile

    from rclpy.serialization import serialize_message

    from qmacn_ros.bag.writer import BagWriter, BagWriterConfig
    from qmacn_ros.fleet.admission import Admission
    from qmacn_ros.fleet.recorded_limits import recorded_limits, recorder_sizes
    from qmacn_ros.interface import topics

    messages, project = _recorder_messages()
    limits, gate = recorded_limits(recorder_sizes(project)), Admission(None)
    out = {}
    with tempfile.TemporaryDirectory() as tmp, BagWriter(Path(tmp) / "bag", BagWriterConfig()) as writer:
        for name, (topic, msg) in messages.items():
            data, limit = serialize_message(msg), limits[topic]
            if topic not in writer.topics:
                writer.add_topic(topic, topics.lookup(topic)[0].msgtype)
            check = _best(lambda data=data, topic=topic, limit=limit: gate.admits(topic, data, limit), 20)

            def write(data=data, topic=topic) -> None:
                writer.write(topic, 0, data)
                writer.flush()

            out[name] = {"topic": topic, "bytes": len(data), "check_ms": check * 1e3,
                         "write_ms": _best(write) * 1e3, "admitted": gate.admits(topic, data, limit)}
    return out


def _receiver(mode: str, seconds: float, ready, done, queue) -> None:
    import rclpy
    from qmacn_msgs.msg import Move
    from rclpy.executors import SingleThreadedExecutor

    from qmacn_ros.fleet.admission import Admission
    from qmacn_ros.interface import topics
    from qmacn_ros.interface.message_limits import Sizes, topic_limit
    from qmacn_ros.nodes import qos

    rclpy.init(domain_id=DOMAIN)
    node = rclpy.create_node("receiver")
    gate, limit = Admission(None), topic_limit(topics.MOVE, Sizes(4, 7, 200, 5))
    got = [0]

    def on_raw(data: bytes) -> None:
        got[0] += 1
        gate.admits("/m", data, limit)

    def on_msg(msg: object) -> None:
        got[0] += 1

    node.create_subscription(Move, "/bench/move", on_raw if mode == "raw_check" else on_msg,
                             qos.profile(topics.MOVE.qos(0).reader()), raw=mode == "raw_check")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    ready.set()
    start = _cpu()
    while not done.is_set():
        if mode == "idle":
            time.sleep(0.05)
        else:
            executor.spin_once(timeout_sec=0.05)
    queue.put({"cpu_s": _cpu() - start, "callbacks": got[0]})


def _flooder(seconds: float, ready, done, queue) -> None:
    import rclpy
    from qmacn_msgs.msg import Move

    from qmacn_ros.interface import topics
    from qmacn_ros.nodes import qos

    rclpy.init(domain_id=DOMAIN)
    node = rclpy.create_node("flooder")
    pub = node.create_publisher(Move, "/bench/move", qos.profile(topics.MOVE.qos(0)))
    ready.wait(30)
    while pub.get_subscription_count() == 0:
        time.sleep(0.05)
    msg = Move(action_probabilities=array.array("f", [0.2] * 5), signature=bytes(48))
    sent, start = 0, time.monotonic()
    while time.monotonic() - start < seconds:
        pub.publish(msg)
        sent += 1
    time.sleep(1.0)  # let the receiver drain
    done.set()
    queue.put({"sent": sent})


def flood(mode: str, seconds: float) -> dict:
    ctx = mp.get_context("spawn")
    ready, done, q_recv, q_send = ctx.Event(), ctx.Event(), ctx.Queue(), ctx.Queue()
    procs = [ctx.Process(target=_receiver, args=(mode, seconds, ready, done, q_recv)),
             ctx.Process(target=_flooder, args=(seconds, ready, done, q_send))]
    for p in procs:
        p.start()
    sent, recv = q_send.get(timeout=120), q_recv.get(timeout=120)
    for p in procs:
        p.join(timeout=30)
    return {"mode": mode, "sent": sent["sent"], "sent_per_s": sent["sent"] / seconds, **recv,
            "receiver_us_per_message": recv["cpu_s"] / max(sent["sent"], 1) * 1e6,
            "receiver_cpu_share": recv["cpu_s"] / (seconds + 1.0)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--no-flood", action="store_true", help="skip the flood part (seconds of processes)")
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results = {"convert_vs_check": convert_vs_check(), "recorder": recorder_check()}
    if args.no_flood:  # keep the flood rows of the results file, marked as earlier
        earlier = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
        results["flood"] = earlier.get("flood", [])
        results["flood_from_an_earlier_run"] = True
    else:
        results["flood"] = [flood(mode, args.seconds) for mode in ("idle", "raw_check", "converted")]
    for name, r in results["convert_vs_check"].items():
        print(f"{name:28s} {r['bytes']:>9d} B  convert {r['convert_ms']:8.3f} ms  "
              f"check {r['check_ms']:8.4f} ms  {'admitted' if r['admitted'] else 'rejected'}")
    for name, r in results["recorder"].items():
        print(f"recorder {name:28s} {r['bytes']:>9d} B  check {r['check_ms'] * 1e3:7.1f} us  "
              f"write {r['write_ms']:8.3f} ms  {'admitted' if r['admitted'] else 'rejected'}")
    for r in results["flood"]:
        print(f"flood {r['mode']:10s} sent {r['sent']:>7d} ({r['sent_per_s']:.0f}/s)  receiver "
              f"{r['receiver_us_per_message']:.1f} us/message, {r['callbacks']} callbacks, "
              f"{100 * r['receiver_cpu_share']:.0f} % of a core")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
