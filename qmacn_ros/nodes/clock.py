"""Simulated time in the nodes: ``/clock``, sim-time stamps and timers that never follow it.

The mapping (episode, step) -> simulated time is :class:`qmacn_ros.interface.sim_time.SimTime`; here it
becomes messages (:func:`time_msg`, :class:`ClockPublisher`, the sim's ``/clock``). Every node honours
the standard ``use_sim_time`` parameter (rclpy declares it): its ROS clock then follows ``/clock``. The
fleet's own timers (the sim's tick, which drives the lockstep, its timeouts and latency figures; the
recorder's flushes and status; any periodic report) run on the steady clock instead
(:func:`steady_timer`): a timer on a sim-time clock stops while the simulation stands, and the sim only
advances the simulation from its own timer (docs/fleet.md "Simulated time").
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from qmacn_ros.interface.sim_time import NS_PER_S

__all__ = ["ClockPublisher", "steady_timer", "time_msg"]


def time_msg(ns: int) -> Time:
    """A ``builtin_interfaces/Time`` of ``ns`` nanoseconds."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def steady_timer(node: Node, period_s: float, callback: Callable[[], Any]) -> Any:
    """``node.create_timer`` on the steady clock: it fires on wall time whatever ``use_sim_time`` says."""
    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


class ClockPublisher:
    """Publishes ``/clock`` each time the simulated time advances (never backwards, never twice)."""

    def __init__(self, publisher: Any) -> None:
        self.publisher = publisher
        self.last_ns = -1
        self._msg = ClockMsg()

    def advance(self, ns: int) -> bool:
        """Publish ``ns`` if it is later than the last published time; True if it did."""
        if ns <= self.last_ns:
            return False
        self.last_ns = int(ns)
        self._msg.clock = time_msg(ns)
        self.publisher.publish(self._msg)
        return True
