"""``visualization_msgs/MarkerArray`` of the fleet for RViz: UAVs, users coloured by serving UAV, coverage.

Coverage disc radius: the ground distance within which the lowest MCS closes at boresight gain,
sqrt(r_3D^2 - h^2) with r_3D from the link budget (``qmacn_ros.env.channel.range_for_level_m``). It is an
upper bound on where a UAV can serve (interference and the beam pattern shrink it).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from qmacn_ros.env.channel import range_for_level_m
from qmacn_ros.env.config import EnvConfig
from qmacn_ros.nodes.convert import header

MARKER_PERIOD_S = 0.1  # markers are for viewing: at most 10 per second

_PALETTE = [(0.89, 0.10, 0.11), (0.22, 0.49, 0.72), (0.30, 0.69, 0.29), (0.60, 0.31, 0.64),
            (1.00, 0.50, 0.00), (0.65, 0.34, 0.16), (0.97, 0.51, 0.75), (0.10, 0.75, 0.81)]
_UNSERVED = ColorRGBA(r=0.55, g=0.55, b=0.55, a=0.8)


def uav_color(m: int, alpha: float = 1.0) -> ColorRGBA:
    r, g, b = _PALETTE[m % len(_PALETTE)]
    return ColorRGBA(r=r, g=g, b=b, a=alpha)


def coverage_radius_m(config: EnvConfig) -> float:
    """Ground radius of the lowest MCS's boresight range at the flight altitude (0 if out of reach)."""
    r3d = range_for_level_m(config.channel.mcs_sensitivity_dbm[0], config.channel)
    h = config.world.altitude_m
    return math.sqrt(r3d * r3d - h * h) if r3d > h else 0.0


def fleet_markers(stamp: Time, uav_xy: np.ndarray, altitude_m: np.ndarray, alive: np.ndarray,
                  user_xy: np.ndarray, serving_uav: np.ndarray, coverage_m: float) -> MarkerArray:
    """Markers of one step (arrays of the environment's batch row 0)."""
    lifetime = Duration(sec=0)
    markers = []
    for m, (x, y) in enumerate(np.asarray(uav_xy)):
        uav = Marker(header=header(stamp), ns="uavs", id=m, type=Marker.SPHERE, action=Marker.ADD,
                     lifetime=lifetime, color=uav_color(m, 1.0 if alive[m] else 0.3))
        uav.pose.position = Point(x=float(x), y=float(y), z=float(altitude_m[m]))
        uav.pose.orientation.w = 1.0
        uav.scale.x = uav.scale.y = uav.scale.z = 60.0
        disc = Marker(header=header(stamp), ns="coverage", id=m, type=Marker.CYLINDER, action=Marker.ADD,
                      lifetime=lifetime, color=uav_color(m, 0.15 if alive[m] else 0.0))
        disc.pose.position = Point(x=float(x), y=float(y), z=0.5)
        disc.pose.orientation.w = 1.0
        disc.scale.x = disc.scale.y = 2.0 * coverage_m
        disc.scale.z = 1.0
        markers += [uav, disc]
    users = Marker(header=header(stamp), ns="users", id=0, type=Marker.POINTS, action=Marker.ADD,
                   lifetime=lifetime)
    users.pose.orientation.w = 1.0
    users.scale.x = users.scale.y = 30.0
    users.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in np.asarray(user_xy)]
    users.colors = [uav_color(int(s)) if s >= 0 else _UNSERVED for s in np.asarray(serving_uav)]
    markers.append(users)
    return MarkerArray(markers=markers)


class MarkerView:
    """The sim's markers on ``publisher``: at most one array per ``period_s``, only while subscribed."""

    def __init__(self, publisher: Any, coverage_m: float, period_s: float = MARKER_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.publisher, self.coverage_m, self.period_s, self.clock = publisher, coverage_m, period_s, clock
        self._last = -math.inf

    def publish(self, stamp: Time, info: Any) -> None:
        """The markers of a step's ``StepInfo`` (batch row 0), unless some were published less than
        ``period_s`` ago or nobody subscribes."""
        now = self.clock()
        if now - self._last >= self.period_s and self.publisher.get_subscription_count():
            self._last = now
            self.publisher.publish(fleet_markers(stamp, info.uav_xy[0], info.altitude_m[0], info.alive[0],
                                                 info.user_xy[0], info.serving_uav[0], self.coverage_m))
