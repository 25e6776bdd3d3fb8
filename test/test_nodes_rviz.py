"""RViz-ready: a viewer subscribing with RViz's default QoS (reliable, volatile, keep last 5) gets the
markers and the standard views from a running sim (docs/fleet.md "Standard topics"); the recorder leaves
the views out unless named; config/qmacn.rviz is a valid RViz 2 configuration of those topics."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
import yaml
from fleet_helpers import N_UAVS, ROOT, STEPS, make_agent, make_sim, write_small_profile

from qmacn_ros.interface import topics
from qmacn_ros.interface.geodesy import GeodeticOrigin, geodetic_to_enu

ORIGIN = GeodeticOrigin(-33.9, 151.2, 58.0)  # not the default: the fixes must use the profile's


def _rviz_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _noisy_profile(path: Path) -> Path:
    write_small_profile(path)
    data = yaml.safe_load(path.read_text())
    data["env"]["noise"]["state_noise"] = True
    data["geodetic_origin"] = {"latitude_deg": ORIGIN.latitude_deg, "longitude_deg": ORIGIN.longitude_deg,
                               "altitude_m": ORIGIN.altitude_m}
    path.write_text(yaml.safe_dump(data))
    return path


def _key(stamp) -> tuple[int, int]:
    return stamp.sec, stamp.nanosec


def test_rviz_default_qos_gets_markers_and_standard_views(ros, tmp_path):
    from geometry_msgs.msg import PoseArray
    from nav_msgs.msg import Odometry
    from qmacn_msgs.msg import UavState, UserStates
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import BatteryState, NavSatFix
    from visualization_msgs.msg import MarkerArray

    from qmacn_ros.nodes import qos

    profile = _noisy_profile(tmp_path / "noisy.yaml")
    viewer = ros.make_node("rviz_like")
    got: dict[str, list] = {}

    def sub(cls, name, profile_=None):
        got[name] = []
        viewer.create_subscription(cls, name, got[name].append, profile_ or _rviz_qos())

    sub(MarkerArray, qos.MARKERS)
    sub(PoseArray, topics.USER_POSES.name())
    for m in range(N_UAVS):
        sub(Odometry, topics.ODOMETRY.name(m))
        sub(NavSatFix, topics.GPS_FIX.name(m))
        sub(BatteryState, topics.BATTERY.name(m))
    sub(UavState, qos.UAV_STATES, qos.uav_states_qos())  # the custom views, to compare with
    sub(UserStates, qos.USERS, qos.users_qos())
    agents = [make_agent(ros, profile, m) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=0, inference_episodes=2, wait_for_learner=False,
                   startup_settle_s=1.0)
    assert ros.spin_until(lambda: sim.finished, timeout_s=90.0) and agents, sim.statistics()
    every = 2 * (STEPS + 1)  # k = 0..T of both episodes
    ros.spin_until(lambda: len(got[qos.USERS]) == every and len(got[qos.UAV_STATES]) == N_UAVS * every,
                   timeout_s=10.0)

    assert got[qos.MARKERS], "RViz's default QoS got no MarkerArray"
    states: dict[tuple, list] = {}
    for s in got[qos.UAV_STATES]:
        states.setdefault((s.uav_id, _key(s.header.stamp)), []).append(s)
    variance = sim.standard.views.gps_variance_m2
    assert variance == pytest.approx(25.0, rel=1e-3)  # the default GPS law, 5 m RMS per axis
    for m in range(N_UAVS):
        odoms, fixes = got[topics.ODOMETRY.name(m)], got[topics.GPS_FIX.name(m)]
        batteries = got[topics.BATTERY.name(m)]
        for name, msgs in ((f"odom {m}", odoms), (f"fix {m}", fixes), (f"battery {m}", batteries)):
            assert len(msgs) >= STEPS, name  # reliable: every step once the sim saw the subscriber
        for o in odoms:  # the true pose of the UavState of the same stamp (the stamp the sim gave the step)
            assert (o.header.frame_id, o.child_frame_id) == ("map", f"uav_{m}/base_link")
            p = o.pose.pose.position
            assert any((s.true_position.x, s.true_position.y, s.true_position.z) == (p.x, p.y, p.z)
                       for s in states[(m, _key(o.header.stamp))])
        starts = 0
        for a, b in pairwise(odoms):  # twist: the step's movement / step_s (10 s)
            moved = np.array([b.pose.pose.position.x - a.pose.pose.position.x,
                              b.pose.pose.position.y - a.pose.pose.position.y])
            twist = np.array([b.twist.twist.linear.x, b.twist.twist.linear.y])
            if np.any(twist != 0.0):
                assert twist * 10.0 == pytest.approx(moved, abs=1e-9)
            elif np.any(moved != 0.0):
                starts += 1  # an episode's step 0 (no movement yet), back at the map centre
        assert starts <= 1
        for f in fixes:  # the GPS reading: its error is the injected state noise, its covariance the variance
            assert f.header.frame_id == f"uav_{m}/gps_link" and f.latitude == pytest.approx(-33.9, abs=0.1)
            assert f.position_covariance_type == NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
            assert list(f.position_covariance) == pytest.approx([variance, 0, 0, 0, variance, 0, 0, 0, 0])
            east, north, up = (float(v) for v in geodetic_to_enu(f.latitude, f.longitude, f.altitude, ORIGIN))
            assert any(abs(east - s.gps_position.x) < 1e-6 and abs(north - s.gps_position.y) < 1e-6
                       and abs(up - s.altitude_m) < 1e-6 for s in states[(m, _key(f.header.stamp))])
        assert any(abs(f.latitude - b.latitude) > 0 for f, b in pairwise(fixes))
        for b in batteries:
            assert b.voltage == pytest.approx(15.2) and b.capacity == pytest.approx(5.87)
            assert any(b.percentage == pytest.approx(s.battery_fraction, rel=1e-6) and b.present == s.alive
                       for s in states[(m, _key(b.header.stamp))])
    users = {_key(u.header.stamp): u for u in got[qos.USERS]}
    assert len(got[topics.USER_POSES.name()]) >= STEPS
    for poses in got[topics.USER_POSES.name()]:
        mine = users[_key(poses.header.stamp)]
        assert poses.header.frame_id == "map"
        assert [(p.position.x, p.position.y) for p in poses.poses] == [(q.x, q.y) for q in mine.positions]

    late = []  # transient local: a viewer that comes after the run still draws the latest fleet
    viewer.create_subscription(MarkerArray, qos.MARKERS, late.append, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert ros.spin_until(lambda: late, timeout_s=10.0)
    assert _key(late[-1].markers[0].header.stamp) == _key(got[qos.MARKERS][-1].markers[0].header.stamp)


def _recorder(ros, bag: Path, **params):
    from fleet_helpers import params as parameters

    from qmacn_ros.nodes.recorder_node import RecorderNode

    return ros.add_node(RecorderNode(context=ros.context, parameter_overrides=parameters(
        bag_path=str(bag), n_uavs=2, flush_interval_s=0.1, discovery_period_s=0.1, **params)))


def test_the_recorder_leaves_the_views_out_unless_named(ros, tmp_path):
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    from qmacn_ros.nodes import qos

    odom = topics.ODOMETRY.name(0)
    pub_node = ros.make_node("publisher")
    views = pub_node.create_publisher(Odometry, odom, qos.profile(topics.ODOMETRY.qos(2)))
    extra = pub_node.create_publisher(String, "/fleet/extra", 10)
    recorder = _recorder(ros, tmp_path / "all")
    named = _recorder(ros, tmp_path / "named", topics=f"{odom},/fleet/extra")

    def publish_until(done) -> bool:
        def step() -> bool:
            views.publish(Odometry())
            extra.publish(String(data="x"))
            return done()
        return ros.spin_until(step, timeout_s=15.0, step_s=0.05)

    assert publish_until(lambda: recorder.counts.get("/fleet/extra", 0) > 2 and named.counts.get(odom, 0) > 2)
    ros.spin_until(lambda: False, timeout_s=0.5)  # several more discovery rounds
    assert odom not in recorder.counts and "/fleet/extra" in recorder.counts  # discovered, but a view
    assert views.get_subscription_count() == 1  # only the recorder that names it


def test_rviz_config_is_valid_and_shows_the_fleet():
    config = yaml.safe_load((ROOT / "config" / "qmacn.rviz").read_text())
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "map"
    displays = {d["Class"]: d for d in manager["Displays"]}
    assert {"rviz_default_plugins/TF", "rviz_default_plugins/MarkerArray", "rviz_default_plugins/Odometry",
            "rviz_default_plugins/PoseArray", "rviz_default_plugins/Grid"} <= set(displays)
    for d in manager["Displays"]:
        if "Topic" not in d:
            continue
        topic = d["Topic"]
        name = topic["Value"]
        row, _ = topics.lookup(name)
        assert topic["Reliability Policy"] == "Reliable" and topic["Durability Policy"] == "Volatile"
        assert row.reliability == topics.RELIABLE, name  # RViz's default subscription matches the writer
        assert d["Enabled"] is True
    assert displays["rviz_default_plugins/MarkerArray"]["Topic"]["Value"] == topics.MARKERS.name()
    assert displays["rviz_default_plugins/PoseArray"]["Topic"]["Value"] == topics.USER_POSES.name()
    odometry = [d["Topic"]["Value"] for d in manager["Displays"]
                if d["Class"] == "rviz_default_plugins/Odometry"]
    assert odometry == [topics.ODOMETRY.name(m) for m in range(len(odometry))] and len(odometry) >= 4
