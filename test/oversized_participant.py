"""A keyless participant sending oversized messages on the fleet's domain (not a test module itself).

Run beside ``scripts/fleet.sh`` by test_fleet_oversized_script.py (``python test/oversized_participant.py
N_UAVS OUT.json``: runs until SIGINT or SIGTERM, then writes what it sent). Three times a second it sends
a 1.6 MB status array (200 000 words) on every status topic the sim and the learner read (each agent's
policy status, the learner's, the recorder's), and every second a parameter packet with 100 000 tensor
names for every UAV: the two oversized messages of issue #26 (rclpy took ~300 ms to convert such a status
array, an agent 67 ms to loop over such a packet's names).
"""

from __future__ import annotations

import array
import sys

from qmacn_msgs.msg import ActorParameters
from rogue_participant import run_participant  # the script's folder is on sys.path
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.nodes import qos

STATUS_WORDS = 200_000  # 1.6 MB
PACKET_NAMES = 100_000
STATUS_PERIOD_S = 1 / 3
PACKET_PERIOD_S = 1.0


class Oversized:
    """Publishers of oversized status arrays and parameter packets, on timers of ``node``."""

    def __init__(self, node, n_uavs: int) -> None:
        self.n_uavs = n_uavs
        self.sent = {"status_arrays": 0, "parameter_packets": 0}
        topics = [qos.agent_status_topic(m) for m in range(n_uavs)]
        topics += [qos.LEARNER_STATUS, qos.RECORDER_STATUS]
        self.status_pubs = [node.create_publisher(UInt64MultiArray, t, qos.status_qos()) for t in topics]
        self.param_pub = node.create_publisher(ActorParameters, qos.ACTOR_PARAMETERS,
                                               qos.actor_parameters_qos(n_uavs))
        self.status = UInt64MultiArray(data=array.array("Q", range(STATUS_WORDS)))
        self.packet = ActorParameters(version=10**6, architecture="x",
                                      names=[f"t{i}" for i in range(PACKET_NAMES)])
        node.create_timer(STATUS_PERIOD_S, self.send_statuses)
        node.create_timer(PACKET_PERIOD_S, self.send_packets)

    def send_statuses(self) -> None:
        for pub in self.status_pubs:
            pub.publish(self.status)
            self.sent["status_arrays"] += 1

    def send_packets(self) -> None:
        for m in range(self.n_uavs):
            self.packet.uav_id = m
            self.param_pub.publish(self.packet)
            self.sent["parameter_packets"] += 1


def main(argv: list[str]) -> int:
    return run_participant(Oversized, "oversized", argv)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
