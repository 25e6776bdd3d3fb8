"""The QoS profiles are those of docs/architecture.md "Topics", and the recorder's match each publisher."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh")

from rclpy.qos import DurabilityPolicy as D
from rclpy.qos import ReliabilityPolicy as R

from qmacn_ros.nodes import qos

TABLE = {  # topic: (publisher profile, reliability, durability, depth)
    qos.UAV_STATES: (qos.uav_states_qos(), R.RELIABLE, D.VOLATILE, 1000),
    qos.USERS: (qos.users_qos(), R.RELIABLE, D.VOLATILE, 100),
    qos.observation_topic(2): (qos.observation_qos(), R.RELIABLE, D.VOLATILE, 100),
    qos.move_topic(2): (qos.move_qos(), R.RELIABLE, D.TRANSIENT_LOCAL, 100),
    qos.EXPERIENCE: (qos.experience_qos(), R.RELIABLE, D.VOLATILE, 1000),
    qos.ACTOR_PARAMETERS: (qos.actor_parameters_qos(4), R.RELIABLE, D.TRANSIENT_LOCAL, 4),
    qos.EPISODE_METRICS: (qos.episode_metrics_qos(), R.RELIABLE, D.TRANSIENT_LOCAL, 100),
    qos.MARKERS: (qos.markers_qos(), R.RELIABLE, D.TRANSIENT_LOCAL, 5),
    qos.LEARNER_STATUS: (qos.status_qos(), R.RELIABLE, D.TRANSIENT_LOCAL, 1),
    qos.RECORDER_STATUS: (qos.status_qos(), R.RELIABLE, D.TRANSIENT_LOCAL, 1),
    qos.agent_status_topic(2): (qos.status_qos(), R.RELIABLE, D.TRANSIENT_LOCAL, 1),
}


@pytest.mark.parametrize("topic", sorted(TABLE))
def test_profiles_match_the_table_and_the_recorder_matches(topic):
    profile, reliability, durability, depth = TABLE[topic]
    assert (profile.reliability, profile.durability, profile.depth) == (reliability, durability, depth)
    rec = qos.recording_qos(topic, 4)
    # a subscription matches when it asks no more than offered: reliable needs a reliable writer,
    # transient local needs a transient-local writer
    assert rec.reliability == R.BEST_EFFORT or reliability == R.RELIABLE
    assert rec.durability == D.VOLATILE or durability == D.TRANSIENT_LOCAL


def test_topic_names():
    assert qos.observation_topic(3) == "/fleet/uav_3/observation"
    assert qos.move_topic(0) == "/fleet/uav_0/move"
    assert qos.agent_status_topic(1) == "/fleet/uav_1/policy_status"
    with pytest.raises(ValueError, match="not a fleet topic"):
        qos.recording_qos("/elsewhere", 4)
