"""Map-frame ENU metres <-> WGS-84 (qmacn_ros/interface/geodesy.py) against hand-derived numbers, and the
profile's geodetic_origin section: validated, outside the env digest and the recorded profile."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from qmacn_ros.interface.geodesy import (
    WGS84_A,
    WGS84_B,
    GeodeticOrigin,
    ecef_to_geodetic,
    enu_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_enu,
)
from qmacn_ros.interface.profile import config_dict, env_digest, load_config
from qmacn_ros.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]
EQUATOR = GeodeticOrigin(0.0, 0.0, 0.0)


def test_wgs84_constants():
    assert abs(WGS84_B - 6356752.314245) < 1e-6  # the published semi-minor axis


def test_at_the_equator_east_and_up_by_hand():
    # the origin is ECEF (a, 0, 0); east is +y, up is +x
    lat, lon, alt = enu_to_geodetic(1000.0, 0.0, 0.0, EQUATOR)
    assert float(lat) == pytest.approx(0.0, abs=1e-12)
    assert float(lon) == pytest.approx(math.degrees(math.atan2(1000.0, WGS84_A)), abs=1e-12)
    assert float(alt) == pytest.approx(math.hypot(WGS84_A, 1000.0) - WGS84_A, abs=1e-6)  # 0.0784 m
    lat, lon, alt = enu_to_geodetic(0.0, 0.0, 2500.0, EQUATOR)
    assert (float(lat), float(lon)) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert float(alt) == pytest.approx(2500.0, abs=1e-6)
    assert [float(v) for v in geodetic_to_ecef(0.0, 90.0, 10.0)] == pytest.approx([0.0, WGS84_A + 10, 0.0],
                                                                                  abs=1e-6)


def test_at_the_north_pole_north_is_towards_longitude_180():
    pole = GeodeticOrigin(90.0, 0.0, 0.0)
    pole_ecef = [float(v) for v in geodetic_to_ecef(90.0, 0.0, 0.0)]
    assert pole_ecef == pytest.approx([0.0, 0.0, WGS84_B], abs=1e-6)
    lat, lon, alt = enu_to_geodetic(0.0, 1000.0, 0.0, pole)
    # the meridian's radius of curvature at the pole is a^2 / b
    rho = WGS84_A**2 / WGS84_B
    assert abs(float(lon)) == pytest.approx(180.0, abs=1e-9)
    assert float(lat) == pytest.approx(90.0 - math.degrees(1000.0 / rho), abs=1e-9)
    assert float(alt) == pytest.approx(1000.0**2 / (2.0 * rho), abs=1e-5)
    assert float(enu_to_geodetic(0.0, 0.0, 7.0, GeodeticOrigin(-90.0, 30.0, 0.0))[2]) == pytest.approx(7.0,
                                                                                                     abs=1e-6)


def test_small_offsets_follow_the_radii_of_curvature():
    """Near the origin dlat = n / M and dlon = e / (N cos lat), M and N the meridian and prime-vertical
    radii of curvature (second-order terms are below 1e-5 m at 10 m)."""
    origin = GeodeticOrigin()  # the profile's default site
    e2 = 1.0 - (WGS84_B / WGS84_A) ** 2
    phi = math.radians(origin.latitude_deg)
    w = math.sqrt(1.0 - e2 * math.sin(phi) ** 2)
    n_radius, m_radius = WGS84_A / w, WGS84_A * (1.0 - e2) / w**3
    lat, lon, alt = enu_to_geodetic(10.0, -20.0, 30.0, origin)
    assert math.radians(float(lat) - origin.latitude_deg) * m_radius == pytest.approx(-20.0, abs=1e-4)
    assert math.radians(float(lon) - origin.longitude_deg) * n_radius * math.cos(phi) == pytest.approx(
        10.0, abs=1e-4)
    assert float(alt) == pytest.approx(30.0, abs=1e-4)


@pytest.mark.parametrize("origin", [GeodeticOrigin(), EQUATOR, GeodeticOrigin(-33.9, 151.2, 58.0),
                                    GeodeticOrigin(89.999, 179.9, -20.0), GeodeticOrigin(-90.0, -180.0, 0.0)])
def test_round_trip(origin):
    rng = np.random.default_rng(7)
    enu = rng.uniform([-20e3, -20e3, -100.0], [20e3, 20e3, 3000.0], size=(500, 3))
    geo = enu_to_geodetic(enu[:, 0], enu[:, 1], enu[:, 2], origin)
    assert np.all(np.abs(geo[0]) <= 90.0) and np.all(np.abs(geo[1]) <= 180.0)
    back = np.stack(geodetic_to_enu(*geo, origin), axis=-1)
    assert np.abs(back - enu).max() < 1e-6
    again = np.stack(ecef_to_geodetic(*geodetic_to_ecef(*geo)), axis=-1)
    assert np.abs(again[:, 2] - geo[2]).max() < 1e-6 and np.abs(again[:, 0] - geo[0]).max() < 1e-10


def test_the_profile_section_is_validated_and_outside_the_digests(tmp_path):
    default = load_config(ROOT / "config" / "default.yaml")
    assert default.geodetic_origin == GeodeticOrigin()  # the shipped profiles give the documented default
    assert load_config(ROOT / "config" / "paper.yaml").geodetic_origin == GeodeticOrigin()
    data = yaml.safe_load((ROOT / "config" / "default.yaml").read_text())
    data["geodetic_origin"] = {"latitude_deg": -33.9, "longitude_deg": 151.2, "altitude_m": 58.0}
    moved = tmp_path / "moved.yaml"
    moved.write_text(yaml.safe_dump(data))
    other = load_config(moved)
    assert other.geodetic_origin == GeodeticOrigin(-33.9, 151.2, 58.0)
    assert env_digest(other.env) == env_digest(default.env)
    assert config_dict(other) == config_dict(default) and "geodetic_origin" not in config_dict(other)
    for key, bad in (("latitude_deg", 90.5), ("longitude_deg", -181.0), ("altitude_m", "high")):
        data["geodetic_origin"] = {key: bad}
        moved.write_text(yaml.safe_dump(data))
        with pytest.raises(ConfigError, match=f"geodetic_origin.{key}"):
            load_config(moved)
