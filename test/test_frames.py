"""The fleet's frames (qmacn_ros/interface/frames.py): names, and earth -> map against the geodesy."""

from __future__ import annotations

import numpy as np
import pytest

from qmacn_ros.interface import frames
from qmacn_ros.interface.geodesy import GeodeticOrigin, enu_to_geodetic, geodetic_to_ecef


def _rotate(q, v):
    """``v`` rotated by the unit quaternion ``q`` (x, y, z, w): v + 2 w (u x v) + 2 u x (u x v)."""
    u, w = np.asarray(q[:3]), q[3]
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


def test_names():
    assert (frames.MAP, frames.EARTH) == ("map", "earth")
    assert frames.base_link(3) == "uav_3/base_link"
    assert frames.static_children(0) == ("uav_0/gps_link", "uav_0/antenna_link")


def test_earth_to_map_at_the_equator_and_greenwich():
    """lat 0, lon 0: the origin is (a, 0, 0); east is +y, north +z, up +x (hand-derived)."""
    t, q = frames.earth_to_map(GeodeticOrigin(latitude_deg=0.0, longitude_deg=0.0, altitude_m=0.0))
    assert t == pytest.approx((6378137.0, 0.0, 0.0))
    for enu, ecef in (((1, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 0, 1)), ((0, 0, 1), (1, 0, 0))):
        assert _rotate(q, np.array(enu, float)) == pytest.approx(ecef, abs=1e-12)


@pytest.mark.parametrize("lat, lon, alt", [(55.52972, 7.90611, 0.0), (-33.9, 151.2, 40.0), (89.9, -120, 5.0)])
def test_earth_to_map_places_map_points_where_the_geodesy_does(lat, lon, alt):
    """A map point through the transform equals the same point through enu_to_geodetic and the ECEF of
    that geodetic position (the NavSatFix path), to a millimetre; the quaternion is a unit one."""
    origin = GeodeticOrigin(latitude_deg=lat, longitude_deg=lon, altitude_m=alt)
    t, q = frames.earth_to_map(origin)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    for p in ((0.0, 0.0, 0.0), (3000.0, 0.0, 100.0), (1234.5, 2999.0, 100.0)):
        via_tf = np.asarray(t) + _rotate(q, np.asarray(p))
        via_geodesy = np.array(geodetic_to_ecef(*enu_to_geodetic(*p, origin)))
        assert via_tf == pytest.approx(via_geodesy, abs=1e-3)
