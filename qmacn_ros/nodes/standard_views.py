"""The sim's standard-message views beside the custom ones (docs/fleet.md "Standard topics").

Per UAV ``m``: ``nav_msgs/Odometry`` (true pose and the step's velocity; frame ``map``, child
``uav_<m>/base_link``), ``sensor_msgs/NavSatFix`` (the GPS reading on WGS-84 from the profile's
``geodetic_origin``; its error is the env's injected state noise, its covariance that noise's variance) and
``sensor_msgs/BatteryState``; the users as one ``geometry_msgs/PoseArray`` (frame ``map``). The figures
are :mod:`qmacn_ros.fleet.standard_views`'; this module only builds the messages and publishes them.

Built only while someone subscribes, like the custom views; who subscribes is asked of the graph at
most every ``SUBSCRIBERS_PERIOD_S`` (13 count queries cost ~60 us with 4 UAVs, too much for every step),
so a new viewer gets its first message within that time of matching. Each topic's last message is
updated in place for the next step (an rclpy message with nested fields costs ~10 times more to build than
to update), and the fixes are converted only while some fix topic has a subscriber.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, NavSatFix, NavSatStatus
from std_msgs.msg import Header

from qmacn_ros.fleet.sim_effects import Views
from qmacn_ros.fleet.standard_views import StandardViews, UavFigures
from qmacn_ros.interface import frames, topics

SUBSCRIBERS_PERIOD_S = 0.25


def odometry_msg(stamp: Time, m: int, f: UavFigures, reuse: Odometry | None = None) -> Odometry:
    """UAV ``m``'s true pose and velocity (exact: zero covariances); ``reuse``: a message this function
    made for UAV ``m``, its changing fields overwritten (building one anew costs ~10 times more)."""
    msg = reuse if reuse is not None else Odometry(header=Header(frame_id=frames.MAP),
                                                   child_frame_id=frames.base_link(m))
    msg.header.stamp = stamp
    p, v = msg.pose.pose.position, msg.twist.twist.linear  # orientation: identity (the model has no attitude)
    p.x, p.y, p.z = (float(c) for c in f.position_m[m])
    v.x, v.y, v.z = (float(c) for c in f.velocity_mps[m])  # in base_link = map axes
    return msg


def navsatfix_msg(stamp: Time, m: int, fix: np.ndarray, variance_m2: float | None,
                  reuse: NavSatFix | None = None) -> NavSatFix:
    """UAV ``m``'s GPS fix (``fix``: its latitude, longitude, height); covariance diagonal (east, north,
    up) = (var, var, 0), or unknown; ``reuse``: a message this function made for UAV ``m`` and this
    variance."""
    msg = reuse
    if msg is None:
        msg = NavSatFix(header=Header(frame_id=frames.gps_link(m)),
                        status=NavSatStatus(status=NavSatStatus.STATUS_FIX, service=NavSatStatus.SERVICE_GPS))
        if variance_m2 is None:
            msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        else:
            msg.position_covariance = [variance_m2, 0.0, 0.0, 0.0, variance_m2, 0.0, 0.0, 0.0, 0.0]
            msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    msg.header.stamp = stamp
    msg.latitude, msg.longitude, msg.altitude = (float(v) for v in fix[m])
    return msg


def battery_msg(stamp: Time, m: int, f: UavFigures, views: StandardViews,
                reuse: BatteryState | None = None) -> BatteryState:
    """UAV ``m``'s battery: the paper's pack (capacity, voltage); present while the UAV is alive;
    ``reuse``: a message this function made for UAV ``m``."""
    msg = reuse if reuse is not None else BatteryState(
        header=Header(frame_id=frames.base_link(m)), voltage=float(views.voltage_v), temperature=float("nan"),
        capacity=float(views.capacity_ah), design_capacity=float(views.capacity_ah),
        power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN,  # the paper names none
        location=f"uav_{m}")
    alive = bool(f.alive[m])
    msg.header.stamp = stamp
    msg.current, msg.charge = float(f.current_a[m]), float(f.charge_ah[m])
    msg.percentage = float(f.battery_fraction[m])
    msg.power_supply_status = (BatteryState.POWER_SUPPLY_STATUS_DISCHARGING if alive
                               else BatteryState.POWER_SUPPLY_STATUS_NOT_CHARGING)
    msg.power_supply_health = (BatteryState.POWER_SUPPLY_HEALTH_GOOD if alive
                               else BatteryState.POWER_SUPPLY_HEALTH_DEAD)
    msg.present = alive
    return msg


def user_poses_msg(stamp: Time, user_xy: np.ndarray, reuse: PoseArray | None = None) -> PoseArray:
    """The users on the ground (z = 0) as poses in ``map``; ``reuse``: a message this function made."""
    xy = np.asarray(user_xy)
    msg = reuse if reuse is not None else PoseArray(header=Header(frame_id=frames.MAP))
    if len(msg.poses) != len(xy):
        msg.poses = [Pose() for _ in range(len(xy))]  # orientation: identity
    msg.header.stamp = stamp
    for pose, (x, y) in zip(msg.poses, xy.tolist(), strict=True):
        pose.position.x, pose.position.y = x, y
    return msg


class StandardViewPublishers:
    """The sim's standard-topic publishers (rows of :mod:`qmacn_ros.interface.topics`) and their views."""

    def __init__(self, node: Any, n_uavs: int, views: StandardViews,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.views, self.clock = views, clock
        self.per_uav = [[node.publisher(row, m) for m in range(n_uavs)]
                        for row in (topics.ODOMETRY, topics.GPS_FIX, topics.BATTERY)]
        self.users = node.publisher(topics.USER_POSES)
        # the last message of each topic, reused (updated in place) for the next step
        self._odom: list[Odometry | None] = [None] * n_uavs
        self._fix: list[NavSatFix | None] = [None] * n_uavs
        self._battery: list[BatteryState | None] = [None] * n_uavs
        self._users: PoseArray | None = None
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
            fixes = self.views.fixes(e) if any(fix) else None
            for m in range(len(odom)):
                if odom[m]:
                    self._odom[m] = odometry_msg(stamp, m, f, self._odom[m])
                    self.per_uav[0][m].publish(self._odom[m])
                if fixes is not None and fix[m]:
                    self._fix[m] = navsatfix_msg(stamp, m, fixes, self.views.gps_variance_m2, self._fix[m])
                    self.per_uav[1][m].publish(self._fix[m])
                if battery[m]:
                    self._battery[m] = battery_msg(stamp, m, f, self.views, self._battery[m])
                    self.per_uav[2][m].publish(self._battery[m])
        if users[0]:
            self._users = user_poses_msg(stamp, e.out.info.user_xy[0], self._users)
            self.users.publish(self._users)
        self.views.seen(e)
