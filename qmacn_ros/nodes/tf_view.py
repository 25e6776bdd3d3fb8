"""The sim's TF: ``map -> uav_<m>/base_link`` on ``/tf`` per state, the fixed frames (``earth -> map``,
each UAV's sensors) on ``/tf_static``.

Frames and names are :mod:`qmacn_ros.interface.frames` (REP 103/105; docs/fleet.md "Frames and TF").
Like the other views, the dynamic transforms are built only while ``/tf`` has a subscriber, so an
unwatched fleet pays nothing for them; the static ones are published once, transient local, for every
later listener.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from qmacn_ros.interface import frames
from qmacn_ros.interface.geodesy import GeodeticOrigin

__all__ = ["TfView", "static_message", "tf_message"]


def _transform(stamp: Time, parent: str, child: str, xyz: tuple[float, ...],
               xyzw: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)) -> TransformStamped:
    """``parent -> child``; the rotation defaults to none (the model has no attitude: axes as map's)."""
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = xyzw
    return t


def tf_message(stamp: Time, uav_xy: np.ndarray, altitude_m: np.ndarray, alive: np.ndarray) -> TFMessage:
    """``map -> uav_<m>/base_link`` at the true position ``(x, y, altitude)`` of every alive UAV ``m``."""
    return TFMessage(transforms=[
        _transform(stamp, frames.MAP, frames.base_link(m), (float(uav_xy[m, 0]), float(uav_xy[m, 1]),
                                                            float(altitude_m[m])))
        for m in range(len(alive)) if alive[m]])


def static_message(n_uavs: int, origin: GeodeticOrigin | None = None, stamp: Time | None = None) -> TFMessage:
    """``earth -> map`` at ``origin`` (if given), then every UAV's fixed frames
    (:func:`qmacn_ros.interface.frames.static_children`) at its body origin."""
    stamp = Time() if stamp is None else stamp
    earth = [] if origin is None else [
        _transform(stamp, frames.EARTH, frames.MAP, *frames.earth_to_map(origin))]
    return TFMessage(transforms=earth + [_transform(stamp, frames.base_link(m), child, (0.0, 0.0, 0.0))
                                         for m in range(n_uavs) for child in frames.static_children(m)])


class TfView:
    """Publishes the static frames at once and :meth:`publish` each state's transforms when watched."""

    def __init__(self, tf_pub: Any, static_pub: Any, n_uavs: int,
                 origin: GeodeticOrigin | None = None) -> None:
        self.tf_pub, self.static_pub = tf_pub, static_pub
        static_pub.publish(static_message(n_uavs, origin))

    def publish(self, stamp: Time, info: Any) -> bool:
        """The transforms of a state's ``StepInfo`` (batch entry 0); False when nobody subscribes."""
        if not self.tf_pub.get_subscription_count():
            return False
        self.tf_pub.publish(tf_message(stamp, info.uav_xy[0], info.altitude_m[0], info.alive[0]))
        return True
