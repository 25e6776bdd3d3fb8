"""The recorder over DDS writes only what passes its topic's limits (#26 item 3): an over-long, a malformed
and a genuine message on table topics, and one on a topic outside the table (written unchecked)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
pytest.importorskip("qmacn_msgs", reason="qmacn_msgs not built: run scripts/setup.sh")

from qmacn_ros.bag.reader import read_bag

N_UAVS = 2


def test_oversized_and_malformed_messages_are_counted_not_written(ros, tmp_path: Path):
    from qmacn_msgs.msg import EpisodeMetrics, UavState
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import String

    from qmacn_ros.interface import topics
    from qmacn_ros.nodes import qos
    from qmacn_ros.nodes.recorder_node import RecorderNode

    recorder = ros.add_node(RecorderNode(context=ros.context, parameter_overrides=[
        Parameter("bag_path", value=str(tmp_path / "bag")), Parameter("n_uavs", value=N_UAVS),
        Parameter("discovery_period_s", value=0.1), Parameter("diagnostics_period_s", value=3600.0)]))
    node = ros.make_node("publisher")
    metrics = node.create_publisher(EpisodeMetrics, qos.EPISODE_METRICS, qos.episode_metrics_qos())
    states = node.create_publisher(UavState, qos.UAV_STATES, qos.uav_states_qos())
    extra = node.create_publisher(String, "/fleet/extra", 10)
    assert ros.spin_until(lambda: "/fleet/extra" in recorder.counts and states.get_subscription_count() > 0
                          and metrics.get_subscription_count() > 0)

    genuine = EpisodeMetrics(episode=1, mode="training", energy_consumed_j=[1.0] * N_UAVS,
                             final_residual_j=[2.0] * N_UAVS)
    metrics.publish(genuine)
    metrics.publish(EpisodeMetrics(energy_consumed_j=[1.0] * 10_000))  # 80 kB: over the byte limit
    metrics.publish(EpisodeMetrics(energy_consumed_j=[1.0] * (N_UAVS + 1)))  # one energy too many
    good_state = serialize_message(UavState(episode=1, step=2, uav_id=1, alive=True))
    states.publish(good_state[:40])  # serialized bytes cut short
    states.publish(good_state)
    extra.publish(String(data="x" * 100_000))  # outside the table: no limits
    metrics_topic, states_topic = topics.EPISODE_METRICS.name(), topics.UAV_STATES.name()
    expected = {"size_limit": 1, "shape_limit": 1, "cdr_malformed": 1}
    assert ros.spin_until(lambda: recorder.admission.counts() == expected
                          and recorder.counts[states_topic] == recorder.counts[metrics_topic] == 1
                          and recorder.counts["/fleet/extra"] == 1), (recorder.admission.counts(),
                                                                      recorder.counts)
    health = recorder._health(0.0)
    assert health.rejected == expected
    recorder.close()

    contents = read_bag(tmp_path / "bag")
    written = {m.topic: m.data for m in contents.messages}  # one message each (counted above)
    assert deserialize_message(written[metrics_topic], EpisodeMetrics) == genuine  # padding may differ
    assert written[states_topic] == good_state
    assert len(written["/fleet/extra"]) > 100_000
