"""The fleet's coordinate frames (REP 103 axes, REP 105 names; docs/fleet.md "Frames and TF"). No rclpy.

``map``: the world-fixed frame of the environment, ENU (x east, y north, z up; REP 103), origin at the
map's south-west ground corner, so a UAV at ``(x, y)`` flying at ``altitude_m`` is at ``(x, y, altitude_m)``;
every fleet message with a position (``UavState``, ``UserStates``, markers) has ``frame_id: map``.
Below it, per UAV ``m`` (a tf prefix per robot, as multi-robot ROS 2 setups do):

* ``uav_<m>/base_link``: the UAV's body at its true position, axes parallel to ``map`` (the model has
  no attitude); ``map -> uav_<m>/base_link`` on ``/tf`` every step while the UAV is alive;
* ``uav_<m>/gps_link`` and ``uav_<m>/antenna_link``: its GPS receiver and its 60 GHz array, at the body
  origin (the model places both there); ``uav_<m>/base_link -> ...`` on ``/tf_static``.

Above it, ``earth`` (REP 105: ECEF, WGS-84) -> ``map`` on ``/tf_static``: the map's origin is the
profile's ``geodetic_origin`` (:mod:`qmacn_ros.interface.geodesy`), its axes east, north, up there
(:func:`earth_to_map`). No ``odom`` frame: the sim knows the true pose, nothing drifts to be corrected
(REP 105 allows leaving it out).
"""

from __future__ import annotations

import math

from qmacn_ros.interface.geodesy import GeodeticOrigin, geodetic_to_ecef

EARTH, MAP = "earth", "map"

__all__ = ["EARTH", "MAP", "antenna_link", "base_link", "earth_to_map", "gps_link", "static_children"]


def base_link(uav_id: int) -> str:
    return f"uav_{int(uav_id)}/base_link"


def gps_link(uav_id: int) -> str:
    return f"uav_{int(uav_id)}/gps_link"


def antenna_link(uav_id: int) -> str:
    return f"uav_{int(uav_id)}/antenna_link"


def static_children(uav_id: int) -> tuple[str, ...]:
    """The frames fixed to ``base_link(uav_id)`` (identity transforms on ``/tf_static``)."""
    return gps_link(uav_id), antenna_link(uav_id)


def earth_to_map(origin: GeodeticOrigin) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``earth -> map``: the ECEF position of the map's origin [m] and the rotation (quaternion x, y, z, w)
    whose columns are the east, north and up axes there: ``Rz(lon + 90 deg) Rx(90 deg - lat)``."""
    lat, lon = origin.latitude_deg, origin.longitude_deg
    xyz = tuple(float(v) for v in geodetic_to_ecef(lat, lon, origin.altitude_m))
    yaw, roll = math.radians(lon) + math.pi / 2, math.pi / 2 - math.radians(lat)
    sz, cz, sx, cx = math.sin(yaw / 2), math.cos(yaw / 2), math.sin(roll / 2), math.cos(roll / 2)
    return xyz, (cz * sx, sz * sx, cx * sz, cz * cx)
