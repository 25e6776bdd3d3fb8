"""``ros2 run qmacn_ros foxglove_bridge``: the live fleet over the Foxglove WebSocket protocol.

Every ``discovery_period_s`` it looks for topics with a publisher and advertises each as a Foxglove channel
(message encoding ``cdr``, the topic's full ``ros2msg`` schema: :mod:`qmacn_ros.fleet.foxglove`). While a
client subscribes to a channel, the node subscribes the topic raw (``raw=True``), with the table's QoS for a
fleet topic (interface/topics.py) or one adapted to the publishers for any other, and forwards each
message's CDR bytes unchanged, logged at the node's clock (simulated time under ``use_sim_time``). With
no client, it subscribes nothing, so it costs the fleet nothing. The server binds to ``host``:``port``
(loopback by default); ``scripts/fleet.sh --foxglove [PORT]`` starts it (docs/fleet.md "Live view in
Foxglove").
"""

from __future__ import annotations

from typing import Any

import foxglove
from foxglove.websocket import ChannelView, Client

from qmacn_ros.fleet.foxglove import MESSAGE_ENCODING, Demand, FoxgloveSettings, channel_schema, table_qos
from qmacn_ros.nodes import qos as fleet_qos
from qmacn_ros.nodes.clock import steady_timer
from qmacn_ros.nodes.common import FleetNode, declare_settings, main_for, message_class
from qmacn_ros.nodes.recorder_node import adapted_qos


class _Listener:
    """The server's subscribe/unsubscribe callbacks (its threads): counted in a :class:`Demand`."""

    def __init__(self, demand: Demand) -> None:
        self.demand = demand

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.demand.subscribe(channel.topic)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        self.demand.unsubscribe(channel.topic)


class FoxgloveBridgeNode(FleetNode):
    """Advertises the graph's topics to Foxglove clients and forwards the subscribed ones."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        self.settings = declare_settings(self, FoxgloveSettings, "foxglove_bridge")
        s = self.settings
        self.demand = Demand()
        self.fox = foxglove.Context()
        self.server = foxglove.start_server(name="qmacn_ros fleet", host=s.host, port=s.port,
                                            context=self.fox, server_listener=_Listener(self.demand),
                                            supported_encodings=[MESSAGE_ENCODING])
        self.channels: dict[str, tuple[str, foxglove.Channel]] = {}  # topic -> (type, channel)
        self.skipped: set[str] = set()
        self.subs: dict[str, Any] = {}
        self.forwarded: dict[str, int] = {}
        self._discover()
        steady_timer(self, s.discovery_period_s, self._discover)  # wall time, also with use_sim_time
        steady_timer(self, 0.1, self._follow_demand)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{s.host}:{self.server.port} "
                               f"(subprotocol foxglove.sdk.v1)")

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or topic in self.skipped or not types:
                continue
            if not self.settings.forwards(topic):
                self.skipped.add(topic)
                continue
            schema = channel_schema(types[0])
            try:
                message_class(types[0])
            except (ImportError, AttributeError, ValueError) as exc:
                schema, why = None, f"its Python type is not importable ({exc})"
            else:
                why = f"no .msg definition of {types[0]} found"
            if schema is None:
                self.skipped.add(topic)
                self.get_logger().warning(f"not forwarding {topic}: {why}")
                continue
            channel = foxglove.Channel(topic, message_encoding=MESSAGE_ENCODING, context=self.fox,
                                       schema=foxglove.Schema(name=schema.name, encoding=schema.encoding,
                                                              data=schema.text.encode()))
            self.channels[topic] = (types[0], channel)
            self.forwarded[topic] = 0

    def _follow_demand(self) -> None:
        """Subscribe what the clients want, unsubscribe what none wants any more (on the node's thread)."""
        start, stop = self.demand.changes(set(self.subs))
        for topic in stop:
            self.destroy_subscription(self.subs.pop(topic))
        for topic in start:
            if topic in self.channels:
                self._subscribe(topic)

    def _subscribe(self, topic: str) -> None:
        msgtype, channel = self.channels[topic]
        row_qos = table_qos(topic)
        if row_qos is not None:
            profile = fleet_qos.profile(row_qos)
        else:
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            profile = adapted_qos(offered, depth=10)
        self.subs[topic] = self.create_subscription(
            message_class(msgtype), topic, lambda data, t=topic, c=channel: self._forward(t, c, data),
            profile, raw=True)

    def _forward(self, topic: str, channel: foxglove.Channel, data: bytes) -> None:
        channel.log(data, log_time=self.get_clock().now().nanoseconds)
        self.forwarded[topic] += 1

    def close(self) -> None:
        self.server.stop()
        total = sum(self.forwarded.values())
        self.log_late(f"Foxglove server stopped: {total} messages forwarded on "
                      f"{sum(1 for n in self.forwarded.values() if n)} of {len(self.channels)} channels")


def main(argv: list[str] | None = None) -> int:
    return main_for(FoxgloveBridgeNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
