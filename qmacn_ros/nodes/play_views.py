"""``qmacn-play --standard-views``: the sim's standard views of a bag's states, by the sim's own converters.

Each recorded state (:class:`qmacn_ros.bag.views.RecordedStates`, a ``StepOutput`` rebuilt from the bag's
``UavState``/``UserStates``) goes through what the sim's ``_do_views`` uses: :class:`TfView` (``/tf``;
``/tf_static`` once, transient local), :class:`MarkerView` and :class:`StandardViewPublishers`
(Odometry, NavSatFix, BatteryState, the users' PoseArray; figures by
:class:`qmacn_ros.fleet.standard_views.StandardViews`), stamped as the sim stamped the state, on the
topics of the bag's fleet namespace. A view topic the bag holds already (the recorder records the markers;
a ``topics`` list may have named the others) is not rebuilt: it is played from the bag, never twice.
"""

from __future__ import annotations

from typing import Any

from qmacn_ros.bag.views import RecordedStates, StateDue
from qmacn_ros.fleet.sim_effects import Views
from qmacn_ros.fleet.standard_views import StandardViews
from qmacn_ros.interface import topics
from qmacn_ros.interface.topics import Topic
from qmacn_ros.nodes import qos
from qmacn_ros.nodes.clock import time_msg
from qmacn_ros.nodes.common import message_class
from qmacn_ros.nodes.markers import MarkerView, coverage_radius_m
from qmacn_ros.nodes.standard_views import StandardViewPublishers
from qmacn_ros.nodes.tf_view import TfView

__all__ = ["ViewsReplay"]


class _Muted:
    """Stands for a publisher of a topic the bag holds: nobody subscribes it, it publishes nothing."""

    def get_subscription_count(self) -> int:
        return 0

    def publish(self, msg: Any) -> None:
        pass


class _Publishers:
    """``publisher(row, uav_id)`` as the sim's node has it (the table's type and QoS), on the bag's fleet
    namespace; a muted one for a topic the bag holds."""

    def __init__(self, node: Any, namespace: str, recorded: set[str]) -> None:
        self.node, self.namespace, self.recorded = node, namespace, recorded
        self.rebuilt: dict[str, Any] = {}  # topic -> its publisher
        self.from_bag: list[str] = []

    def publisher(self, row: Topic, uav_id: int | None = None, n_uavs: int = 0) -> Any:
        name = row.name(uav_id, self.namespace)
        if name in self.recorded:
            self.from_bag.append(name)
            return _Muted()
        pub = self.node.create_publisher(message_class(row.msgtype), name, qos.profile(row.qos(n_uavs)))
        self.rebuilt[name] = pub
        return pub


class ViewsReplay:
    """The standard views of ``states`` on ``node``'s publishers; :meth:`publish` one state."""

    def __init__(self, node: Any, states: RecordedStates, views: StandardViews) -> None:
        self.states = states
        n = states.n_uavs
        self.pubs = _Publishers(node, states.namespace, set(states.contents.topics))
        self.tf = TfView(self.pubs.publisher(topics.TF), self.pubs.publisher(topics.TF_STATIC), n,
                         views.origin)  # publishes /tf_static at once (transient local)
        markers = self.pubs.publisher(topics.MARKERS)
        self.markers = (None if isinstance(markers, _Muted)
                        else MarkerView(markers, coverage_radius_m(states.config)))
        self.standard = StandardViewPublishers(self.pubs, n, views)
        self.published = 0  # states published
        self.damaged = 0  # states whose UavStates were not those of UAVs 0..M-1

    def watched(self) -> list[Any]:
        """The rebuilt per-state publishers (not ``/tf_static``: it waits, latched, for late listeners)."""
        return [p for name, p in self.pubs.rebuilt.items() if name != topics.TF_STATIC.name()]

    def publish(self, due: StateDue) -> None:
        """The views of one recorded state, as the sim published them (only on watched topics)."""
        rebuilt = self.states.output(due)
        if rebuilt is None:
            self.damaged += 1
            return
        stamp_ns, out = rebuilt
        stamp = time_msg(stamp_ns)
        self.tf.publish(stamp, out.info)
        if self.markers is not None:
            self.markers.publish(stamp, out.info)
        self.standard.publish(stamp, Views(due.episode, due.step, out))
        self.published += 1
