"""Where the map frame lies on the Earth: the profile's ``geodetic_origin`` section and the conversion of
local ENU metres (the map frame: x east, y north, z up, REP 103) to WGS-84 latitude, longitude and
ellipsoidal height (what ``sensor_msgs/NavSatFix`` carries), and back.

The conversion is exact (no flat-Earth approximation): ENU -> ECEF by the tangent-plane rotation at the
origin, ECEF -> geodetic by Heikkinen's closed form (Heikkinen 1982; as in Zhu 1994), so it holds at any
distance and at the poles. Pure numpy, no rclpy; the sim's standard views use it
(qmacn_ros/fleet/standard_views.py, docs/fleet.md "Standard topics").

The origin is ROS presentation only: it changes no simulation, so it is not part of the environment
digest (:func:`qmacn_ros.interface.profile.env_digest`) nor of an experiment's or checkpoint's
recorded profile (:func:`qmacn_ros.interface.profile.config_dict`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qmacn_ros.schema import bounded

WGS84_A = 6378137.0  # semi-major axis [m]
WGS84_F = 1.0 / 298.257223563  # flattening
WGS84_B = WGS84_A * (1.0 - WGS84_F)  # semi-minor axis [m]
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared

# The paper names no site. The default is the site of the wind data its action noise is drawn from
# (Horns Rev 1, Feng & Shen 2015; the environment's wind rose, docs/environment.md): a placeholder that
# puts the fleet somewhere on a map, not a claim about where the paper's scenario is.
HORNS_REV_1 = (55.52972, 7.90611)


@dataclass(frozen=True)
class GeodeticOrigin:
    """The profile's ``geodetic_origin``: the WGS-84 position of the map frame's (0, 0, 0), the south-west
    corner of the service map at ground level."""

    latitude_deg: float = bounded(HORNS_REV_1[0], ge=-90.0, le=90.0, doc="WGS-84 latitude, degrees north")
    longitude_deg: float = bounded(HORNS_REV_1[1], ge=-180.0, le=180.0, doc="WGS-84 longitude, degrees east")
    altitude_m: float = bounded(0.0, ge=-11000.0, le=100000.0,
                                doc="height of the map's ground above the WGS-84 ellipsoid, m")


def geodetic_to_ecef(lat_deg, lon_deg, alt_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Earth-centred, Earth-fixed coordinates [m] of WGS-84 geodetic positions (arrays broadcast)."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sin_lat = np.sin(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sin_lat * sin_lat)  # prime-vertical radius of curvature
    h = np.asarray(alt_m, dtype=float)
    return ((n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat) * np.sin(lon),
            (n * (1.0 - WGS84_E2) + h) * sin_lat)


def ecef_to_geodetic(x, y, z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """WGS-84 latitude [deg], longitude [deg] and ellipsoidal height [m] of ECEF positions (Heikkinen's
    closed form; valid everywhere but within some 40 km of the Earth's centre)."""
    x, y, z = (np.asarray(v, dtype=float) for v in (x, y, z))
    a, b, e2 = WGS84_A, WGS84_B, WGS84_E2
    ep2 = (a * a - b * b) / (b * b)
    p = np.hypot(x, y)
    f = 54.0 * b * b * z * z
    g = p * p + (1.0 - e2) * z * z - e2 * (a * a - b * b)
    c = e2 * e2 * f * p * p / (g * g * g)
    s = np.cbrt(1.0 + c + np.sqrt(c * c + 2.0 * c))
    k = s + 1.0 + 1.0 / s
    pp = f / (3.0 * k * k * g * g)
    q = np.sqrt(1.0 + 2.0 * e2 * e2 * pp)
    r0 = (-pp * e2 * p / (1.0 + q)
          + np.sqrt(np.maximum(0.5 * a * a * (1.0 + 1.0 / q) - pp * (1.0 - e2) * z * z / (q * (1.0 + q))
                               - 0.5 * pp * p * p, 0.0)))
    t = p - e2 * r0
    u = np.sqrt(t * t + z * z)
    v = np.sqrt(t * t + (1.0 - e2) * z * z)
    z0 = b * b * z / (a * v)
    return (np.degrees(np.arctan2(z + ep2 * z0, p)), np.degrees(np.arctan2(y, x)),
            u * (1.0 - b * b / (a * v)))


def _enu_axes(origin: GeodeticOrigin) -> np.ndarray:
    """Rows: the east, north and up unit vectors at ``origin`` in ECEF."""
    lat, lon = math.radians(origin.latitude_deg), math.radians(origin.longitude_deg)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])


def enu_to_geodetic(east, north, up, origin: GeodeticOrigin) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """WGS-84 (latitude [deg], longitude [deg], ellipsoidal height [m]) of map-frame ENU positions [m]
    relative to ``origin`` (arrays broadcast)."""
    e, n, u = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (east, north, up)))
    x0, y0, z0 = geodetic_to_ecef(origin.latitude_deg, origin.longitude_deg, origin.altitude_m)
    d = np.stack([e, n, u], axis=-1) @ _enu_axes(origin)
    return ecef_to_geodetic(x0 + d[..., 0], y0 + d[..., 1], z0 + d[..., 2])


def geodetic_to_enu(lat_deg, lon_deg, alt_m, origin: GeodeticOrigin
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map-frame ENU positions [m] relative to ``origin`` of WGS-84 geodetic positions (the inverse of
    :func:`enu_to_geodetic`)."""
    x, y, z = geodetic_to_ecef(lat_deg, lon_deg, alt_m)
    x0, y0, z0 = geodetic_to_ecef(origin.latitude_deg, origin.longitude_deg, origin.altitude_m)
    d = np.stack(np.broadcast_arrays(x - x0, y - y0, z - z0), axis=-1) @ _enu_axes(origin).T
    return d[..., 0], d[..., 1], d[..., 2]
