"""The live view's pure parts (docs/fleet.md "Live view in Foxglove"): the bridge's settings, which topics
it forwards, the ``ros2msg`` schema of each channel, and which ROS subscriptions the clients' demand needs.

The node (:mod:`qmacn_ros.nodes.foxglove_bridge`) subscribes raw to a topic only while a Foxglove client
subscribes to its channel, and forwards the CDR bytes unchanged; the schema text is the one the bag
writer stores (:func:`qmacn_ros.bag.typestore.message_definition`: the installed ``.msg`` files with their
comments and every dependency), so the live view and a recorded bag describe a topic alike. No rclpy and
no foxglove here.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from qmacn_ros.bag import typestore
from qmacn_ros.interface import topics
from qmacn_ros.interface.topics import Qos
from qmacn_ros.schema import ConfigError, bounded

SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LOOPBACK = "127.0.0.1"


@dataclass(frozen=True)
class FoxgloveSettings:
    """ROS parameters of the ``foxglove_bridge`` node (config/fleet.yaml ``foxglove_bridge``)."""

    host: str = bounded(LOOPBACK, doc="address the WebSocket server binds to; 127.0.0.1 = this host only")
    port: int = bounded(8765, ge=0, le=65535, doc="TCP port of the WebSocket server; 0 = any free port")
    topics: str = bounded("", doc="comma-separated topic names: forward only these; empty = every topic")
    exclude: str = bounded("/parameter_events", doc="comma-separated topic names never forwarded")
    discovery_period_s: float = bounded(1.0, gt=0.0, doc="period of the search for new topics, s")

    def __post_init__(self) -> None:
        if not self.host.strip():
            raise ConfigError("host", "must name an address, e.g. 127.0.0.1")
        for field, names in (("topics", self.topic_list()), ("exclude", self.exclude_list())):
            for name in names:
                if not name.startswith("/"):
                    raise ConfigError(field, f"topic names must be absolute, got {name!r}")

    def topic_list(self) -> list[str]:
        return _names(self.topics)

    def exclude_list(self) -> list[str]:
        return _names(self.exclude)

    def forwards(self, topic: str) -> bool:
        """Whether a topic of this name is offered to the clients."""
        wanted = self.topic_list()
        return topic not in self.exclude_list() and (not wanted or topic in wanted)


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


@dataclass(frozen=True)
class ChannelSchema:
    """What a Foxglove channel advertises for a ROS type: its name (``pkg/msg/Name``) and ``ros2msg`` text."""

    name: str
    text: str
    encoding: str = SCHEMA_ENCODING


def channel_schema(msgtype: str) -> ChannelSchema | None:
    """The schema of ``msgtype`` as the bag writer stores it; for a type the fleet's typestore does not
    know, its installed ``.msg`` files (``share/<pkg>/msg``) with every dependency; None if neither has it."""
    name = typestore.normalize_type_name(msgtype)
    try:
        text = typestore.message_definition(typestore.fleet_typestore(), name)[0]
    except KeyError:
        text = typestore.rosbag2_full_text(name)
    return None if text is None else ChannelSchema(name, text)


def table_qos(topic: str) -> Qos | None:
    """The QoS the fleet's topic table gives ``topic`` (a per-UAV or fleet-wide row), or None if not a
    table topic. A row whose depth is the number of UAVs gets a depth of one: a viewer wants the latest."""
    try:
        row, _ = topics.lookup(topic)
    except ValueError:
        return None
    return row.qos(1)


class Demand:
    """How many clients subscribe to each topic, counted from the server's threads, read by the node's."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: dict[str, int] = {}

    def subscribe(self, topic: str) -> None:
        with self._lock:
            self._counts[topic] = self._counts.get(topic, 0) + 1

    def unsubscribe(self, topic: str) -> None:
        with self._lock:
            left = self._counts.get(topic, 0) - 1
            if left > 0:
                self._counts[topic] = left
            else:
                self._counts.pop(topic, None)

    def wanted(self) -> set[str]:
        """The topics at least one client subscribes to."""
        with self._lock:
            return set(self._counts)

    def changes(self, subscribed: set[str]) -> tuple[list[str], list[str]]:
        """(topics to subscribe, topics to unsubscribe), sorted, for a node that subscribes ``subscribed``."""
        wanted = self.wanted()
        return sorted(wanted - subscribed), sorted(subscribed - wanted)
