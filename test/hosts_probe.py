"""Probes run inside the fleet's host namespaces by test_fleet_hosts.py (not a test module itself).

``dds-pub``: publish std_msgs/String on /probe ten times a second until stopped.
``dds-sub N [S]``: exit 0 after N messages on /probe (1 if fewer within S seconds, default 60).
``udp-recv PORT SECONDS``: count UDP datagrams received on PORT for SECONDS, print the count.
``udp-send ADDR PORT N``: send N datagrams to ADDR:PORT.
"""

from __future__ import annotations

import socket
import sys
import time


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


def main(argv: list[str]) -> int:
    role = argv[0]
    if role in ("dds-pub", "dds-sub"):
        return dds(role, int(argv[1]) if len(argv) > 1 else 0, float(argv[2]) if len(argv) > 2 else 60.0)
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
