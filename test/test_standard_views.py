"""The sim's standard views (qmacn_ros/fleet/standard_views.py, nodes/standard_views.py) from real env
steps: the fix's error is the env's injected GPS noise, its covariance that noise's variance, the
velocity the step's movement, the battery the paper's pack."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.env.config import with_noise
from qmacn_ros.fleet.sim_effects import Views
from qmacn_ros.fleet.standard_views import StandardViews, gps_variance_m2
from qmacn_ros.interface.geodesy import GeodeticOrigin, geodetic_to_enu

ROOT = Path(__file__).resolve().parents[1]
ORIGIN = GeodeticOrigin(-33.9, 151.2, 58.0)
HOVER, EAST, WEST, NORTH = 0, 1, 2, 3


def _env(noise: str = "state") -> MobileAccessEnv:
    return MobileAccessEnv(with_noise(load_env_config(ROOT / "config" / "default.yaml"), noise), 1, seed=0)


def test_gps_variance_is_the_state_noise_law_s():
    cfg = with_noise(load_env_config(ROOT / "config" / "default.yaml"), "state").noise
    # Var z = sigma^2 v^(2/k) Gamma(v - 2/k) / Gamma(v) (k = 0.2, v = 40, sigma^2 = 0.22), times 5 m squared:
    # the docs' "5 m RMS per axis"
    by_hand = 5.0**2 * 0.22 * 40.0**10 * math.gamma(30.0) / math.gamma(40.0)
    assert gps_variance_m2(cfg) == pytest.approx(by_hand, rel=1e-12)
    assert by_hand == pytest.approx(25.0, rel=1e-3)
    assert gps_variance_m2(with_noise(load_env_config(ROOT / "config" / "default.yaml"), "none").noise) == 0.0
    strong = with_noise(load_env_config(ROOT / "config" / "default.yaml"), "state", "strong").noise
    unit = strong.strong.gps_unit_m
    assert gps_variance_m2(strong) == pytest.approx(by_hand * (unit / 5.0) ** 2, rel=1e-12)


def test_fix_error_is_the_injected_noise_and_velocity_the_move():
    env = _env("state")
    views = StandardViews(env.config, ORIGIN)
    out = env.reset(episode_seeds=[11])
    first = views.uavs(Views(0, 0, out))
    views.seen(Views(0, 0, out))
    assert np.all(first.velocity_mps == 0.0)  # step 0: no movement yet
    for k, actions in enumerate(([HOVER, EAST, WEST, NORTH], [EAST, EAST, NORTH, HOVER]), start=1):
        before = out.info.uav_xy[0].copy()
        out = env.step(np.array([actions]))
        f, fix = views.uavs(Views(0, k, out)), views.fixes(Views(0, k, out))
        views.seen(Views(0, k, out))
        east, north, up = geodetic_to_enu(fix[:, 0], fix[:, 1], fix[:, 2], ORIGIN)
        error = np.stack([east, north], axis=-1) - out.info.uav_xy[0]
        injected = env._gps[0, k]  # the state noise n_s the env drew for this step (s_real = s_ideal + n_s)
        assert np.abs(injected).max() > 0.01
        assert np.abs(error - injected).max() < 1e-6
        assert np.abs(up - out.info.altitude_m[0]).max() < 1e-6  # no noise on the altitude
        assert np.array_equal(f.position_m[:, :2], out.info.uav_xy[0])
        step = {HOVER: (0, 0), EAST: (1, 0), WEST: (-1, 0), NORTH: (0, 1)}
        speed = env.config.uav.speed_mps  # no wind (no action noise): one move of speed x step_s
        expected = np.array([step[a] for a in actions], dtype=float) * speed
        assert f.velocity_mps[:, :2] == pytest.approx(expected, abs=1e-9)
        assert f.velocity_mps[:, :2] == pytest.approx((out.info.uav_xy[0] - before) / 10.0, abs=1e-9)
    skipped = views.uavs(Views(0, 5, out))  # the previous step's views were not seen: no velocity
    assert np.all(skipped.velocity_mps == 0.0)


def test_battery_is_the_paper_s_pack():
    env = _env("none")
    views = StandardViews(env.config, GeodeticOrigin())
    assert views.capacity_ah == pytest.approx(5.870) and views.voltage_v == pytest.approx(15.2)
    out = env.reset(episode_seeds=[3])
    out = env.step(np.array([[HOVER, EAST, WEST, NORTH]]))
    f = views.uavs(Views(0, 1, out))
    capacity_j = 5.870 * 3600.0 * 15.2  # 5870 mAh at 15.2 V, 321.2 kJ
    fraction = out.info.energy_j[0] / capacity_j
    assert f.battery_fraction == pytest.approx(fraction, rel=1e-12)
    assert f.charge_ah == pytest.approx(fraction * 5.870, rel=1e-12)
    # hovering draws ~128.95 W (the paper's rotor model, ../shared/NOTES.md): -8.48 A at 15.2 V
    assert f.current_a[0] == pytest.approx(-128.95 / 15.2, rel=1e-3)
    assert np.all(f.current_a[1:] < f.current_a[0])  # flying draws more than hovering
    assert f.alive.tolist() == [True] * 4


def test_messages():
    pytest.importorskip("sensor_msgs.msg", reason="ROS messages missing: source scripts/env.sh")
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import BatteryState, NavSatFix

    from qmacn_ros.nodes import standard_views as sv

    env = _env("state")
    views = StandardViews(env.config, ORIGIN)
    out = env.reset(episode_seeds=[2])
    views.seen(Views(4, 0, out))
    out = env.step(np.array([[EAST, HOVER, HOVER, HOVER]]))
    f = views.uavs(Views(4, 1, out))
    stamp = Time(sec=12, nanosec=5)
    odom = sv.odometry_msg(stamp, 0, f)
    assert (odom.header.frame_id, odom.child_frame_id, odom.header.stamp) == ("map", "uav_0/base_link", stamp)
    assert (odom.pose.pose.position.x, odom.pose.pose.position.z) == (f.position_m[0, 0], f.position_m[0, 2])
    assert odom.twist.twist.linear.x == pytest.approx(env.config.uav.speed_mps)
    fixes = views.fixes(Views(4, 1, out))
    fix = sv.navsatfix_msg(stamp, 2, fixes, views.gps_variance_m2)
    assert fix.header.frame_id == "uav_2/gps_link"
    assert (fix.latitude, fix.longitude, fix.altitude) == tuple(fixes[2])
    assert fix.position_covariance_type == NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    assert list(fix.position_covariance) == pytest.approx([25.0, 0, 0, 0, 25.0, 0, 0, 0, 0], rel=1e-3)
    unknown = sv.navsatfix_msg(stamp, 2, fixes, None)
    assert unknown.position_covariance_type == NavSatFix.COVARIANCE_TYPE_UNKNOWN
    battery = sv.battery_msg(stamp, 1, f, views)
    assert battery.present and battery.percentage == pytest.approx(f.battery_fraction[1], rel=1e-6)
    assert (battery.capacity, battery.design_capacity, battery.voltage) == pytest.approx((5.87, 5.87, 15.2))
    assert battery.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    poses = sv.user_poses_msg(stamp, out.info.user_xy[0])
    assert poses.header.frame_id == "map" and len(poses.poses) == env.n_users
    assert [(p.position.x, p.position.y) for p in poses.poses] == [tuple(xy) for xy in out.info.user_xy[0]]
    assert all(p.orientation.w == 1.0 and p.position.z == 0.0 for p in poses.poses)

    # reused messages: updated in place, equal to fresh ones of the next step
    later = env.step(np.array([[NORTH, WEST, HOVER, EAST]]))
    views.seen(Views(4, 1, out))
    g, later_fixes = views.uavs(Views(4, 2, later)), views.fixes(Views(4, 2, later))
    then, var = Time(sec=22), views.gps_variance_m2
    for m in range(env.n_uavs):
        old = (sv.odometry_msg(stamp, m, f), sv.navsatfix_msg(stamp, m, fixes, var),
               sv.battery_msg(stamp, m, f, views))
        fresh = (sv.odometry_msg(then, m, g), sv.navsatfix_msg(then, m, later_fixes, var),
                 sv.battery_msg(then, m, g, views))
        assert not any(_same(a, b) for a, b in zip(old, fresh, strict=True))  # the step changed each
        reused = (sv.odometry_msg(then, m, g, old[0]), sv.navsatfix_msg(then, m, later_fixes, var, old[1]),
                  sv.battery_msg(then, m, g, views, old[2]))
        for a, b, c in zip(old, reused, fresh, strict=True):
            assert a is b and _same(b, c), (type(a).__name__, m)
    reused = sv.user_poses_msg(then, later.info.user_xy[0], poses)
    assert reused is poses and _same(reused, sv.user_poses_msg(then, later.info.user_xy[0]))


def _same(a, b) -> bool:
    """Equal messages, field by field (a NaN equals a NaN here: the battery's unmeasured temperature)."""
    for name in a.get_fields_and_field_types():
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif not (x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))):
            return False
    return True


def test_publishers_build_only_what_is_subscribed():
    pytest.importorskip("sensor_msgs.msg", reason="ROS messages missing: source scripts/env.sh")
    from builtin_interfaces.msg import Time

    from qmacn_ros.interface import topics
    from qmacn_ros.nodes.standard_views import SUBSCRIBERS_PERIOD_S, StandardViewPublishers

    class Pub:
        def __init__(self, name):
            self.name, self.subscribers, self.sent = name, 0, []

        def get_subscription_count(self):
            return self.subscribers

        def publish(self, msg):
            self.sent.append(msg)

    class Node:
        def __init__(self):
            self.pubs = {}

        def publisher(self, row, m=None):
            return self.pubs.setdefault(row.name(m), Pub(row.name(m)))

    env = _env("none")
    clock, node = [0.0], Node()
    pubs = StandardViewPublishers(node, env.n_uavs, StandardViews(env.config, ORIGIN), clock=lambda: clock[0])
    out = env.reset(episode_seeds=[1])
    pubs.publish(Time(), Views(0, 0, out))
    assert all(not p.sent for p in node.pubs.values())  # nobody subscribes: nothing built
    node.pubs[topics.GPS_FIX.name(1)].subscribers = 1
    node.pubs[topics.USER_POSES.name()].subscribers = 1
    pubs.publish(Time(), Views(0, 1, out))
    assert all(not p.sent for p in node.pubs.values())  # the graph is asked again only after the period
    clock[0] += SUBSCRIBERS_PERIOD_S
    pubs.publish(Time(), Views(0, 2, out))
    sent = {name for name, p in node.pubs.items() if p.sent}
    assert sent == {topics.GPS_FIX.name(1), topics.USER_POSES.name()}
