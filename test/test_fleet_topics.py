"""One table of the fleet's topics (qmacn_ros/interface/topics.py): docs, bag side and nodes agree."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from qmacn_ros.bag import gaps, metrics
from qmacn_ros.bag.typestore import fleet_typestore
from qmacn_ros.interface import topics

ROOT = Path(__file__).resolve().parents[1]


def _documented() -> dict[str, tuple[str, str, str, str]]:
    """docs/architecture.md "Topics": name (``<m>`` as ``{m}``) -> (type, reliability, durability, depth)."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    section = text[text.index("### Topics"):]
    section = section[:section.index("\n### ", 1)]
    rows = {}
    row = r"^\| `([^`]+)` \| `([^`]+)` \| [^|]+ \| ([^|]+) \|$"
    for name, msgtype, qos in re.findall(row, section, re.M):
        pkg, cls = msgtype.split("/")
        rows[name.replace("<m>", "{m}")] = (
            f"{pkg}/msg/{cls}", topics.BEST_EFFORT if "best effort" in qos else topics.RELIABLE,
            topics.TRANSIENT_LOCAL if "transient local" in qos else topics.VOLATILE,
            re.search(r"depth (?:= )?(\w+)", qos).group(1))
    return rows


def test_the_table_is_the_documented_one():
    documented = _documented()
    assert set(documented) == {row.name(0 if row.per_uav else None).replace("uav_0", "uav_{m}")
                               for row in topics.TOPICS}
    for row in topics.TOPICS:
        name = row.relative if row.absolute else f"{topics.NAMESPACE}/{row.relative}"
        depth = "M" if row.depth is None else str(row.depth)
        assert documented[name] == (row.msgtype, row.reliability, row.durability, depth), name


def test_names_and_lookup():
    assert topics.OBSERVATION.name(3) == "/fleet/uav_3/observation"
    assert topics.AGENT_STATUS.name(1, namespace="/other/") == "/other/uav_1/policy_status"
    assert topics.ACTOR_PARAMETERS.qos(4).depth == 4 and topics.ACTOR_PARAMETERS.qos(0).depth == 1
    every = topics.fleet_topics(4)
    per_uav = sum(row.per_uav for row in topics.TOPICS)
    assert per_uav == 6 and len(every) == len(topics.TOPICS) - per_uav + per_uav * 4
    for name, (row, qos) in every.items():
        found, uav = topics.lookup(name)
        assert found is row and qos == row.qos(4)
        assert (uav is not None) == row.per_uav and row.name(uav) == name
    assert topics.lookup("/x/uav_2/move", "/x") == (topics.MOVE, 2)
    assert topics.DIAGNOSTICS.name(namespace="/x") == "/diagnostics"  # graph-wide, under any namespace
    assert topics.lookup("/diagnostics", "/x") == (topics.DIAGNOSTICS, None)
    for row, name in ((topics.CLOCK, "/clock"), (topics.TF, "/tf"), (topics.TF_STATIC, "/tf_static")):
        assert row.name(namespace="/x") == name and topics.lookup(name) == (row, None) and not row.recorded
    assert topics.CLOCK.qos(4) == topics.Qos(topics.BEST_EFFORT, topics.VOLATILE, 1)  # rclpy TimeSource's
    for bad in ("/elsewhere", "/fleet/uav_x/move", "/fleet/uav_1/moves", "/other/users"):
        with pytest.raises(ValueError, match="not a fleet topic"):
            topics.lookup(bad)
    with pytest.raises(ValueError, match="UAV id"):
        topics.MOVE.name()
    recorded = topics.fleet_topics(2, "/ns", recorded_only=True)
    assert all(row.recorded for row, _ in recorded.values()) and "/ns/uav_1/observation" in recorded
    assert not any(name.endswith("status") for name in recorded)
    assert "/diagnostics" in recorded
    assert topics.ODOMETRY.name(2) == "/fleet/uav_2/odom" and topics.GPS_FIX.name(0) == "/fleet/uav_0/gps/fix"
    assert topics.lookup("/fleet/users/poses") == (topics.USER_POSES, None)
    for row in topics.STANDARD_VIEWS:  # views of recorded data: not recorded, RViz's default QoS matches
        assert row.view and not row.recorded and row.reliability == topics.RELIABLE
        assert row.durability == topics.VOLATILE and row.qos(4).depth >= 5
        assert topics.is_view(row.name(1 if row.per_uav else None))
        assert not any(row is r for r, _ in recorded.values())
    assert not topics.is_view(topics.USERS.name()) and not topics.is_view("/elsewhere")
    markers = topics.MARKERS
    assert (markers.reliability, markers.durability) == (topics.RELIABLE, topics.TRANSIENT_LOCAL)


def test_the_bag_side_uses_the_table():
    store = fleet_typestore()
    for row in topics.TOPICS:
        assert row.msgtype in store.fielddefs, row.msgtype  # the bags are written and decoded with these
    table = (topics.UAV_STATES, topics.USERS, topics.EXPERIENCE, topics.EPISODE_METRICS, topics.OBSERVATION,
             topics.MOVE)
    bag_side = (metrics.UAV_STATE, metrics.USER_STATES, metrics.EXPERIENCE, metrics.EPISODE_METRICS,
                gaps.OBSERVATION, gaps.MOVE)
    assert [row.msgtype for row in table] == list(bag_side)
    assert topics.MOVE.uav_of("/other/uav_12/move") == 12
    assert topics.MOVE.uav_of("/fleet/uav_1/observation") is None


def _msgtype(cls: type) -> str:
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def test_every_topic_the_nodes_create_is_in_the_table(ros, tmp_path):
    pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")
    from fleet_helpers import N_UAVS, make_agent, make_learner, make_sim, params, write_small_profile
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from qmacn_ros.nodes.recorder_node import RecorderNode

    profile = write_small_profile(tmp_path / "small.yaml")
    nodes = [make_sim(ros, profile), make_learner(ros, profile, tmp_path / "ckpt.pt"),
             *(make_agent(ros, profile, m) for m in range(N_UAVS)),
             ros.add_node(RecorderNode(context=ros.context, parameter_overrides=params(
                 bag_path=str(tmp_path / "bag"), n_uavs=N_UAVS)))]
    seen = set()
    for node in nodes:
        endpoints = [(p, True) for p in node.publishers] + [(s, False) for s in node.subscriptions]
        for endpoint, is_writer in endpoints:
            name = endpoint.topic_name
            if name in ("/rosout", "/parameter_events"):
                continue
            row, _ = topics.lookup(name)
            seen.add(row)
            assert _msgtype(endpoint.msg_type) == row.msgtype, name
            want, got = row.qos(N_UAVS), endpoint.qos_profile
            assert got.reliability == (ReliabilityPolicy.RELIABLE if want.reliable
                                       else ReliabilityPolicy.BEST_EFFORT), name
            assert got.durability == (DurabilityPolicy.TRANSIENT_LOCAL if want.transient_local
                                      else DurabilityPolicy.VOLATILE), name
            # a writer keeps the table's depth; a reader may keep more (READER_DEPTH, RECORDER_DEPTH)
            assert got.depth == want.depth if is_writer else got.depth >= want.depth, name
    assert seen == set(topics.TOPICS)


def test_marker_view_rate_limits_and_publishes_only_when_watched():
    pytest.importorskip("visualization_msgs.msg", reason="ROS messages missing: source scripts/env.sh")
    from types import SimpleNamespace

    import numpy as np
    from builtin_interfaces.msg import Time

    from qmacn_ros.nodes.markers import MarkerView

    class Pub:
        subscribers, sent = 0, []

        def get_subscription_count(self):
            return self.subscribers

        def publish(self, msg):
            self.sent.append(msg)

    clock = [10.0]
    pub = Pub()
    view = MarkerView(pub, 100.0, period_s=0.1, clock=lambda: clock[0])
    info = SimpleNamespace(uav_xy=np.zeros((1, 2, 2)), altitude_m=np.ones((1, 2)),
                           alive=np.ones((1, 2), bool), user_xy=np.zeros((1, 3, 2)),
                           serving_uav=np.array([[0, -1, 1]]))
    view.publish(Time(), info)
    assert pub.sent == []  # nobody watches
    pub.subscribers = 1
    for t in (10.0, 10.05, 10.1, 10.15):
        clock[0] = t
        view.publish(Time(), info)
    assert len(pub.sent) == 2 and len(pub.sent[0].markers) == 2 * 2 + 1
