"""Raw subscriptions whose messages pass :class:`qmacn_ros.fleet.admission.Admission` before rclpy converts
them (docs/fleet.md "Bounded cost per message").

:func:`subscribe` takes a topic of the table raw (``raw=True``: the CDR bytes, copied out of DDS, no
conversion), deserializes what is admitted and calls the node's callback with the message. The sender
(``publisher_gid`` of the message info) is asked for only where rclpy declares it (:data:`GIVES_SENDER`:
rclpy 9.1.1, Kilted, and later) and the node spins the single-threaded executor: the Jazzy rclpy (7.1)
has no ``publisher_gid``, and its EventsExecutor fails with ``SystemError`` on any callback that takes
the message info (measured here), so on Jazzy the limits are checked and the rates are not (the
messages a callback drains come with their message info on either executor). Each subscription has its
own mutually exclusive callback group.

Each callback takes every message its subscription holds, not just the one the executor handed it
(:func:`drain`, at most :data:`DRAIN_MAX` more): one pass of rclpy's executor costs ~0.2-0.3 ms, the
checks that reject junk a few µs, so a node that took one message per pass fell behind a keyless flood
and lost genuine messages out of the flooded topic's history (docs/fleet.md "Bounded cost per
message"). The recorder takes what its subscriptions hold in batches (:func:`take`) and writes each batch
at once.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from typing import Any

from rclpy import subscription
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.serialization import deserialize_message

from qmacn_ros.fleet.admission import Admission, RateSettings, Screen, SenderRates
from qmacn_ros.fleet.settings import SINGLE_THREADED
from qmacn_ros.interface.cdr import CDR_MALFORMED
from qmacn_ros.interface.message_limits import Sizes, topic_limit
from qmacn_ros.interface.topics import Topic
from qmacn_ros.nodes import qos
from qmacn_ros.nodes.common import FleetNode, declare_settings, message_class

# rclpy's message info names its sender (rclpy >= 9.1.1 declares the key in its MessageInfo type)
GIVES_SENDER = "publisher_gid" in getattr(getattr(subscription, "MessageInfo", None), "__annotations__", {})
# messages one callback takes after the one it was given, then the other subscriptions' turn: a few ms of
# cheap rejections (the recorder, which writes each, takes its own bound)
DRAIN_MAX = 256


def drain(sub: Any, handle: Callable[[Any, Mapping[str, Any]], None], limit: int = DRAIN_MAX) -> int:
    """Take what ``sub`` (an rclpy subscription, or anything with its ``handle``, ``msg_type`` and
    ``raw``) holds, up to ``limit`` messages, and give each to ``handle`` with its message info; the
    number taken. Stops early when the subscription is empty or destroyed (a node shutting down)."""
    for n in range(limit):
        try:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
        except InvalidHandle:
            return n
        if taken is None:
            return n
        handle(*taken)
    return limit


def take(sub: Any, limit: int, into: list[Any]) -> list[Any]:
    """Append to ``into`` the messages ``sub`` holds (as :func:`drain` takes them, without their message
    info), up to ``limit``, all taken under one hold of its handle; ``into``. Stops early when the
    subscription is empty or destroyed (what was taken before stays in ``into``)."""
    try:
        with sub.handle:
            take_message, msg_type, raw = sub.handle.take_message, sub.msg_type, sub.raw
            for _ in range(limit):
                taken = take_message(msg_type, raw)
                if taken is None:
                    break
                into.append(taken[0])
    except InvalidHandle:
        pass
    return into


def admission(node: FleetNode, section: str) -> Admission:
    """The node's admission: the rate parameters (``sender_rate_hz``, ``sender_burst``) declared on it
    (errors name ``<section>.<parameter>``), its drops counted with the node's."""
    s = declare_settings(node, RateSettings, section)
    return Admission(SenderRates(s.sender_rate_hz, s.sender_burst), node.drops, node.get_logger().warning)


def sender_of(info: Mapping[str, Any] | None) -> Hashable | None:
    """The publisher GID of a message info as a hashable value, or None when the middleware gives none."""
    gid = info.get("publisher_gid") if info else None
    if isinstance(gid, Mapping):
        gid = gid.get("data")
    if gid is None:
        return None
    return gid if isinstance(gid, Hashable) and not isinstance(gid, memoryview) else bytes(gid)


def subscribe(node: FleetNode, gate: Admission, row: Topic, sizes: Sizes, callback: Callable[[Any], None],
              uav_id: int | None = None, reader: bool = True, screen: Screen | None = None) -> Any:
    """A raw subscription of the table's ``row`` (its QoS, its reader depth when ``reader``) that admits
    each message against ``row``'s limits for ``sizes`` (and ``screen``, :meth:`Admission.admits`)
    before ``callback`` gets it converted; each callback drains the subscription (:func:`drain`)."""
    cls, name, limit = message_class(row.msgtype), row.name(uav_id), topic_limit(row, sizes)
    offered = row.qos(sizes.n_uavs)
    subs: list[Any] = []

    def admit(data: bytes, info: Mapping[str, Any] | None) -> None:
        if not gate.admits(name, data, limit, sender_of(info), screen):
            return
        try:
            msg = deserialize_message(data, cls)
        except Exception as exc:  # within its limits yet not convertible (a string that is not UTF-8...)
            gate.reject(CDR_MALFORMED, f"{name}: {exc!r}")
            return
        callback(msg)

    def on_raw(data: bytes, info: Mapping[str, Any] | None = None) -> None:
        admit(data, info)
        if subs:
            drain(subs[0], admit)  # the message info of these names the sender wherever rclpy gives it

    with_info = GIVES_SENDER and node.executor_kind == SINGLE_THREADED
    subs.append(node.create_subscription(cls, name, on_raw if with_info else lambda data: on_raw(data),
                                         qos.profile(offered.reader(row.reader_depth) if reader else offered),
                                         callback_group=MutuallyExclusiveCallbackGroup(), raw=True))
    return subs[0]
