"""Probes run inside the fleet's host namespaces by test_fleet_hosts.py (not a test module itself).

``dds-pub``: publish std_msgs/String on /probe ten times a second until stopped.
``dds-sub N [S]``: exit 0 after N messages on /probe (1 if fewer within S seconds, default 60).
``views FILE SECONDS``: subscribe the sim's viewing topics as a viewer (RViz) would, best effort:
/fleet/users, /fleet/uav_states and /fleet/markers (reliable writers; the markers transient local), plus
/fleet/users once more reliably (the control); write one line a message to FILE, flushed at once
(``<wall time> <reader> <episode> <step> <uav or 0>``; markers: ``<wall time> markers <stamp sec>
<stamp nanosec>``), until SECONDS have passed or it is stopped (SIGINT, SIGTERM).
``udp-recv PORT SECONDS``: count UDP datagrams received on PORT for SECONDS, print the count.
``udp-send ADDR PORT N``: send N datagrams to ADDR:PORT.
"""

from __future__ import annotations

import socket
import sys
import time
from collections.abc import Callable
from typing import Any


def dds(role: str, n: int = 0, wait_s: float = 60.0) -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    rclpy.init()
    node = rclpy.create_node(f"probe_{role.replace('-', '_')}")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    got = []
    if role == "dds-pub":
        pub = node.create_publisher(String, "/probe", qos)
        node.create_timer(0.1, lambda: pub.publish(String(data="probe")))
        deadline = time.monotonic() + 120
    else:
        node.create_subscription(String, "/probe", got.append, qos)
        deadline = time.monotonic() + wait_s
    try:
        while time.monotonic() < deadline and (role == "dds-pub" or len(got) < n):
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        return 0
    print(f"received {len(got)}", flush=True)
    return 0 if role == "dds-pub" or len(got) >= n else 1


def views(path: str, seconds: float) -> int:
    """The ``views`` probe (module docstring)."""
    import rclpy
    from qmacn_msgs.msg import UavState, UserStates
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from visualization_msgs.msg import MarkerArray

    rclpy.init()  # its handlers turn SIGINT and SIGTERM into a shutdown
    node = rclpy.create_node("probe_views")
    best_effort = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    with open(path, "a", buffering=1) as out:  # line-buffered: what it got survives a kill

        def line(reader: str) -> Callable[[Any], None]:
            def take(msg: Any) -> None:
                if reader == "markers":
                    stamp = msg.markers[0].header.stamp if msg.markers else None
                    key = f"{stamp.sec} {stamp.nanosec}" if stamp else "0 0"
                else:
                    key = f"{msg.episode} {msg.step} {getattr(msg, 'uav_id', 0)}"
                out.write(f"{time.time():.3f} {reader} {key}\n")
            return take

        node.create_subscription(UserStates, "/fleet/users", line("users_best_effort"), best_effort)
        node.create_subscription(UserStates, "/fleet/users", line("users_reliable"), reliable)
        node.create_subscription(UavState, "/fleet/uav_states", line("uav_states_best_effort"), best_effort)
        node.create_subscription(MarkerArray, "/fleet/markers", line("markers"), best_effort)
        deadline = time.monotonic() + seconds
        try:
            while time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
        except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
            pass
    return 0


def main(argv: list[str]) -> int:
    role = argv[0]
    if role in ("dds-pub", "dds-sub"):
        return dds(role, int(argv[1]) if len(argv) > 1 else 0, float(argv[2]) if len(argv) > 2 else 60.0)
    if role == "views":
        return views(argv[1], float(argv[2]))
    if role == "udp-recv":
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("0.0.0.0", int(argv[1])))
        s.settimeout(0.2)
        count, end = 0, time.monotonic() + float(argv[2])
        while time.monotonic() < end:
            try:
                s.recv(2048)
                count += 1
            except TimeoutError:
                pass
        print(count, flush=True)
        return 0
    if role == "udp-send":
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for i in range(int(argv[3])):
            s.sendto(b"x" * 64, (argv[1], int(argv[2])))
            if i % 50 == 0:
                time.sleep(0.001)  # never overrun the receiver's socket buffer
        return 0
    raise SystemExit(f"unknown probe {role}")


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
