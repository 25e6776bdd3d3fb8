"""What the recorder may write (#26 item 3; qmacn_ros/fleet/recorded_limits.py): every table topic with
limits, sized by the profile, admits each algorithm's genuine parameter packets; the rest of the table is
recorded unchecked."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")

from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message

from qmacn_ros.env.mobile_access import N_ACTIONS
from qmacn_ros.fleet.packing import pack
from qmacn_ros.fleet.recorded_limits import recorded_limits, recorder_sizes
from qmacn_ros.interface import cdr, topics
from qmacn_ros.interface.profile import resolve_profile
from qmacn_ros.interface.scale import load_scaled
from qmacn_ros.learning.algorithms import ALGORITHMS, NetworkSizes, build_actor
from qmacn_ros.nodes.convert import parameters_msg

M = 3


@pytest.fixture(scope="module")
def project():
    return load_scaled(resolve_profile(""), M)


def test_every_table_topic_but_the_standard_ones_has_a_limit(project):
    limits = recorded_limits(recorder_sizes(project))
    names = topics.fleet_topics(M)
    unchecked = {name for name in names if name not in limits}
    assert unchecked == {topics.DIAGNOSTICS.name(), topics.CLOCK.name(), topics.TF.name(),
                         topics.TF_STATIC.name(), topics.USER_POSES.name(),
                         *(row.name(m) for m in range(M) for row in (topics.ODOMETRY, topics.GPS_FIX,
                                                                     topics.BATTERY))}
    for row in (topics.EPISODE_METRICS, topics.USERS, topics.MARKERS, topics.UAV_STATES):  # fleet-wide
        assert row.name() in limits
    assert topics.AGENT_STATUS.name(M - 1) in limits and topics.RECORDER_STATUS.name() in limits
    assert recorded_limits(recorder_sizes(project), "/other")[topics.MOVE.name(0, "/other")]


@pytest.mark.parametrize("algo", list(ALGORITHMS))
def test_the_parameter_limit_admits_every_algorithms_packets(project, algo):
    env = project.env
    sizes = NetworkSizes(M, env.obs_dim, env.state_dim, N_ACTIONS)
    actor = build_actor(algo, project.actor, project.critic, project.training, sizes, 7, M - 1)
    data = serialize_message(parameters_msg(Time(sec=1), pack(actor, M - 1, 5, "0123456789abcdef")))
    limit = recorded_limits(recorder_sizes(project))[topics.ACTOR_PARAMETERS.name()]
    cdr.check(data, limit.layout, limit.limits, limit.max_bytes)
    with pytest.raises(cdr.CdrError):
        cdr.check(data + bytes(limit.max_bytes), limit.layout, limit.limits, limit.max_bytes)
