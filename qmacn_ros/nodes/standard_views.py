"""The sim's standard-message views beside the custom ones (docs/fleet.md "Standard topics").

Per UAV ``m``: ``nav_msgs/Odometry`` (true pose and the step's velocity; frame ``map``, child
``uav_<m>/base_link``), ``sensor_msgs/NavSatFix`` (the GPS reading on WGS-84 from the profile's
``geodetic_origin``; its error is the env's injected state noise, its covariance that noise's variance) and
``sensor_msgs/BatteryState``; the users as one ``geometry_msgs/PoseArray`` (frame ``map``). The figures
are :mod:`qmacn_ros.fleet.standard_views`'; this module only builds the messages and publishes them.

Built only while someone subscribes, like the custom views; who subscribes is asked of the graph at
most every ``SUBSCRIBERS_PERIOD_S`` (13 count queries cost ~60 us with 4 UAVs, too much for every step),
so a new viewer gets its first message within that time of matching.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, NavSatFix, NavSatStatus
from std_msgs.msg import Header

from qmacn_ros.fleet.sim_effects import Views
from qmacn_ros.fleet.standard_views import StandardViews, UavFigures
from qmacn_ros.interface import frames, topics

SUBSCRIBERS_PERIOD_S = 0.25
_IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)  # the model has no attitude: axes parallel to map


def odometry_msg(stamp: Time, m: int, f: UavFigures) -> Odometry:
    """UAV ``m``'s true pose and velocity (exact: zero covariances)."""
    msg = Odometry(header=Header(stamp=stamp, frame_id=frames.MAP), child_frame_id=frames.base_link(m))
    x, y, z = (float(v) for v in f.position_m[m])
    msg.pose.pose = Pose(position=Point(x=x, y=y, z=z), orientation=_IDENTITY)
    vx, vy, vz = (float(v) for v in f.velocity_mps[m])  # in base_link = map axes
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = vx, vy, vz
    return msg


def navsatfix_msg(stamp: Time, m: int, f: UavFigures, variance_m2: float | None) -> NavSatFix:
    """UAV ``m``'s GPS fix; covariance diagonal (east, north, up) = (var, var, 0), or unknown."""
    lat, lon, alt = (float(v) for v in f.fix[m])
    msg = NavSatFix(header=Header(stamp=stamp, frame_id=frames.gps_link(m)), latitude=lat, longitude=lon,
                    altitude=alt,
                    status=NavSatStatus(status=NavSatStatus.STATUS_FIX, service=NavSatStatus.SERVICE_GPS))
    if variance_m2 is None:
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
    else:
        msg.position_covariance = [variance_m2, 0.0, 0.0, 0.0, variance_m2, 0.0, 0.0, 0.0, 0.0]
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    return msg


def battery_msg(stamp: Time, m: int, f: UavFigures, views: StandardViews) -> BatteryState:
    """UAV ``m``'s battery: the paper's pack (capacity, voltage); present while the UAV is alive."""
    alive = bool(f.alive[m])
    return BatteryState(
        header=Header(stamp=stamp, frame_id=frames.base_link(m)), voltage=float(views.voltage_v),
        temperature=float("nan"), current=float(f.current_a[m]), charge=float(f.charge_ah[m]),
        capacity=float(views.capacity_ah), design_capacity=float(views.capacity_ah),
        percentage=float(f.battery_fraction[m]),
        power_supply_status=(BatteryState.POWER_SUPPLY_STATUS_DISCHARGING if alive
                             else BatteryState.POWER_SUPPLY_STATUS_NOT_CHARGING),
        power_supply_health=(BatteryState.POWER_SUPPLY_HEALTH_GOOD if alive
                             else BatteryState.POWER_SUPPLY_HEALTH_DEAD),
        power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN,  # the paper names none
        present=alive, location=f"uav_{m}")


def user_poses_msg(stamp: Time, user_xy: np.ndarray) -> PoseArray:
    """The users on the ground (z = 0) as poses in ``map``."""
    return PoseArray(header=Header(stamp=stamp, frame_id=frames.MAP), poses=[
        Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=_IDENTITY)
        for x, y in np.asarray(user_xy)])


class StandardViewPublishers:
    """The sim's standard-topic publishers (rows of :mod:`qmacn_ros.interface.topics`) and their views."""

    def __init__(self, node: Any, n_uavs: int, views: StandardViews,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.views, self.clock = views, clock
        self.per_uav = [[node.publisher(row, m) for m in range(n_uavs)]
                        for row in (topics.ODOMETRY, topics.GPS_FIX, topics.BATTERY)]
        self.users = node.publisher(topics.USER_POSES)
        self._asked_at = -float("inf")
        self._wanted: list[list[bool]] = []

    def _subscribed(self) -> list[list[bool]]:
        now = self.clock()
        if now - self._asked_at >= SUBSCRIBERS_PERIOD_S:
            self._asked_at = now
            self._wanted = [[p.get_subscription_count() > 0 for p in pubs]
                            for pubs in (*self.per_uav, [self.users])]
        return self._wanted

    def publish(self, stamp: Time, e: Views) -> None:
        """The views of one step, on the topics somebody subscribes."""
        odom, fix, battery, users = self._subscribed()
        if any(odom) or any(fix) or any(battery):
            f = self.views.uavs(e)
            for m in range(len(odom)):
                if odom[m]:
                    self.per_uav[0][m].publish(odometry_msg(stamp, m, f))
                if fix[m]:
                    self.per_uav[1][m].publish(navsatfix_msg(stamp, m, f, self.views.gps_variance_m2))
                if battery[m]:
                    self.per_uav[2][m].publish(battery_msg(stamp, m, f, self.views))
        if users[0]:
            self.users.publish(user_poses_msg(stamp, e.out.info.user_xy[0]))
        self.views.seen(e)
