"""``/diagnostics`` of a fleet node: a steady-clock timer, the judged statuses as a ``DiagnosticArray``.

The judging is :mod:`qmacn_ros.fleet.diagnostics` (pure); this module only declares the node's
``diagnostics_*`` thresholds, gathers on a timer of the steady clock (wall time: a paused simulation or a
``/clock`` that stopped does not freeze it) and stamps the array with the node's ROS clock (simulated time
under ``use_sim_time``), as ``diagnostic_updater`` publishes it (docs/fleet.md "Diagnostics").
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from qmacn_ros.fleet.diagnostics import DiagnosticsSettings, Reporter, Status
from qmacn_ros.interface import topics
from qmacn_ros.nodes.clock import steady_timer
from qmacn_ros.nodes.common import FleetNode, declare_settings

S = TypeVar("S", bound=DiagnosticsSettings)


def array_of(statuses: list[Status], stamp: object) -> DiagnosticArray:
    """The ``DiagnosticArray`` of ``statuses`` stamped ``stamp`` (builtin_interfaces/Time)."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = [DiagnosticStatus(level=bytes([s.level]), name=s.name, message=s.message,
                                   hardware_id=s.hardware_id,
                                   values=[KeyValue(key=k, value=v) for k, v in s.values])
                  for s in statuses]
    return msg


class Diagnostics:
    """Publishes ``gather(now)``'s snapshot, judged, every ``diagnostics_period_s`` of steady time."""

    def __init__(self, node: FleetNode, settings: DiagnosticsSettings,
                 judge: Callable[[object, object], list[Status]], gather: Callable[[float], object]) -> None:
        self.node, self.gather, self.reporter = node, gather, Reporter(judge)
        self.publisher = node.publisher(topics.DIAGNOSTICS)
        self.timer = steady_timer(node, settings.diagnostics_period_s, self.publish)

    def publish(self) -> None:
        statuses = self.reporter(self.gather(time.monotonic()))
        self.publisher.publish(array_of(statuses, self.node.get_clock().now().to_msg()))


def attach(node: FleetNode, cls: type[S], section: str, judge: Callable[[object, object, S], list[Status]],
           gather: Callable[[float], object]) -> Diagnostics:
    """Declare ``cls``'s thresholds on ``node`` (errors name ``<section>.<parameter>``), start publishing."""
    settings = declare_settings(node, cls, section)
    return Diagnostics(node, settings, lambda now, before: judge(now, before, settings), gather)
