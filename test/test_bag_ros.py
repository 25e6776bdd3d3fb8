"""The recorder and qmacn-play nodes over DDS: raw recording, record -> play -> record, SIGKILL/SIGTERM."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bag_synthetic import synthetic_run, write_run

from qmacn_ros.bag.analyze import main as analyze_main
from qmacn_ros.bag.reader import read_bag

pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
pytest.importorskip("qmacn_msgs", reason="qmacn_msgs not built: run scripts/setup.sh")

ROOT = Path(__file__).resolve().parents[1]


def _recorder(ros, bag: Path, **params):
    from rclpy.parameter import Parameter

    from qmacn_ros.nodes.recorder_node import RecorderNode

    overrides = [
        Parameter("bag_path", value=str(bag)),
        Parameter("n_uavs", value=2),
        Parameter("flush_interval_s", value=0.1),
        Parameter("discovery_period_s", value=0.1),
        Parameter("diagnostics_period_s", value=3600.0),  # its own /diagnostics, recorded, would be extra
    ]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add_node(RecorderNode(context=ros.context, parameter_overrides=overrides))


def _uav_state(step: int):
    from qmacn_msgs.msg import UavState

    msg = UavState(episode=1, step=step, uav_id=step % 2, residual_energy_j=1000.0 - step, alive=True)
    msg.true_position.x = float(step)
    return msg


def test_recorder_writes_raw_cdr_of_fleet_and_discovered_topics(ros, tmp_path):
    from qmacn_msgs.msg import EpisodeMetrics, Move, UavState
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import String

    from qmacn_ros.nodes import qos

    pub_node = ros.make_node("publisher")
    metrics_pub = pub_node.create_publisher(EpisodeMetrics, qos.EPISODE_METRICS, qos.episode_metrics_qos())
    late = EpisodeMetrics(episode=4, mode="training", steps=9, total_reward=1.5)
    metrics_pub.publish(late)  # before the recorder exists: transient local delivers it anyway
    recorder = _recorder(ros, tmp_path / "bag")
    states = pub_node.create_publisher(type(_uav_state(0)), qos.UAV_STATES, qos.uav_states_qos())
    moves = pub_node.create_publisher(Move, qos.move_topic(1), qos.move_qos())
    extra = pub_node.create_publisher(String, "/fleet/extra", 10)
    outside = pub_node.create_publisher(String, "/elsewhere", 10)
    assert ros.spin_until(
        lambda: (
            "/fleet/extra" in recorder.counts
            and states.get_subscription_count() > 0
            and moves.get_subscription_count() > 0
            and extra.get_subscription_count() > 0
        )
    )
    sent = {"uav": [], "move": [], "extra": []}
    for i in range(5):
        sent["uav"].append(_uav_state(i))
        states.publish(sent["uav"][-1])
        sent["move"].append(Move(episode=1, step=i, uav_id=1, action=i % 5))
        moves.publish(sent["move"][-1])
        sent["extra"].append(String(data=f"hello {i}"))
        extra.publish(sent["extra"][-1])
        outside.publish(String(data="not recorded"))
        ros.spin_until(lambda: False, timeout_s=0.02)
    assert ros.spin_until(
        lambda: (
            recorder.counts[qos.UAV_STATES] == 5
            and recorder.counts[qos.move_topic(1)] == 5
            and recorder.counts["/fleet/extra"] == 5
            and recorder.counts[qos.EPISODE_METRICS] == 1
        )
    )
    recorder.close()
    contents = read_bag(tmp_path / "bag")
    assert contents.complete and "/elsewhere" not in contents.topics
    by_topic = {}
    for m in contents.messages:
        by_topic.setdefault(m.topic, []).append(m.data)
    # compared decoded: CDR padding bytes are not defined, so equal messages may differ in them
    assert [deserialize_message(d, UavState) for d in by_topic[qos.UAV_STATES]] == sent["uav"]
    assert [deserialize_message(d, Move) for d in by_topic[qos.move_topic(1)]] == sent["move"]
    assert by_topic["/fleet/extra"] == [serialize_message(m) for m in sent["extra"]]  # no padding in String
    assert [deserialize_message(d, EpisodeMetrics) for d in by_topic[qos.EPISODE_METRICS]] == [late]
    assert contents.topics["/fleet/extra"].msgtype == "std_msgs/msg/String"
    assert contents.topics[qos.UAV_STATES].offered_qos[0].reliability.name == "RELIABLE"  # analysed: lossless
    assert contents.topics[qos.EPISODE_METRICS].offered_qos[0].durability.name == "TRANSIENT_LOCAL"
    decoded = contents.decode([m for m in contents.messages if m.topic == qos.UAV_STATES][3])
    assert decoded.step == 3 and decoded.true_position.x == 3.0


def test_played_bag_recorded_again_is_the_same(ros, tmp_path):
    from qmacn_ros.nodes.play import BagPlayer

    run = synthetic_run(n_episodes=2, steps=3, dt_ns=25_000_000, inference_from=1)
    write_run(tmp_path / "original", run)
    original = read_bag(tmp_path / "original")
    recorder = _recorder(ros, tmp_path / "again")
    player = BagPlayer(ros.make_node("player"), original, rate=1.0)

    def spin(seconds: float) -> None:
        ros.executor.spin_once(timeout_sec=max(seconds, 0.0))

    assert player.wait_for_subscribers(spin, timeout_s=5.0)
    stats = player.play(spin)
    assert stats.published == len(run)
    assert ros.spin_until(lambda: sum(recorder.counts.values()) == len(run))
    recorder.close()
    again = read_bag(tmp_path / "again")
    assert [(m.topic, m.data) for m in again.messages] == [(m.topic, m.data) for m in original.messages]
    t0, r0 = original.messages[0].timestamp_ns, again.messages[0].timestamp_ns
    for o, a in zip(original.messages, again.messages, strict=True):
        due, got = (o.timestamp_ns - t0) / 1e9, (a.timestamp_ns - r0) / 1e9
        assert due - 0.05 <= got <= due + 1.0  # never early; late only by scheduling noise
    span = (again.messages[-1].timestamp_ns - r0) / 1e9
    assert span >= (original.messages[-1].timestamp_ns - t0) / 1e9 - 0.05
    assert analyze_main([str(tmp_path / "again"), "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    live = [r.msg for r in run if r.topic == "/fleet/episode_metrics"]
    assert [r["mode"] for r in rows] == ["training", "inference"]
    for row, msg in zip(rows, live, strict=True):  # the inference episode's reward too
        assert float(row["total_reward"]) == msg.total_reward
        assert float(row["mean_overlap"]) == msg.mean_overlap


def test_a_bag_recorded_before_25_plays_and_records_again_the_same(ros, tmp_path):
    """qmacn-play on a bag of the writer before #25 (no rosbag2 records, uncompressed); recorded again
    (zstd, the default) every message comes back byte for byte, now with type hashes."""
    from mcap.reader import make_reader

    from qmacn_ros.nodes.play import BagPlayer

    original = read_bag(Path(__file__).resolve().parent / "data" / "bag_before_25")
    recorder = _recorder(ros, tmp_path / "again")
    player = BagPlayer(ros.make_node("player"), original, rate=1.0)

    def spin(seconds: float) -> None:
        ros.executor.spin_once(timeout_sec=max(seconds, 0.0))

    assert player.wait_for_subscribers(spin, timeout_s=5.0)
    assert player.play(spin).published == len(original.messages)
    assert ros.spin_until(lambda: sum(recorder.counts.values()) == len(original.messages))
    recorder.close()
    again = read_bag(tmp_path / "again")

    def by_topic(contents) -> dict[str, list[bytes]]:  # DDS keeps each topic's order, not across topics
        return {t: [m.data for m in contents.messages if m.topic == t] for t in original.topics}

    assert by_topic(again) == by_topic(original)
    with (tmp_path / "again" / "again_0.mcap").open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert all(c.metadata["topic_type_hash"].startswith("RIHS01_") for c in summary.channels.values())
    assert analyze_main([str(tmp_path / "again"), "--out", str(tmp_path / "out")]) == 0


def _start_recorder_process(ros, bag: Path, *params: str) -> subprocess.Popen:
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(ros.domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    )
    args = ["-p", f"bag_path:={bag}", "-p", "n_uavs:=1", "-p", "flush_interval_s:=0.2",
            "-p", "diagnostics_period_s:=3600.0", *params]  # only what the test publishes
    return subprocess.Popen(
        [sys.executable, "-m", "qmacn_ros.nodes.recorder_node", "--ros-args", *args],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)
    proc.stderr.close()


def _publish_moves(ros, pub, first: int, n: int) -> list:
    from qmacn_msgs.msg import Move

    out = []
    for i in range(first, first + n):
        msg = Move(episode=0, step=i, uav_id=0, action=i % 5)
        pub.publish(msg)
        out.append(msg)
        ros.spin_until(lambda: False, timeout_s=0.005)
    return out


@pytest.mark.processes
def test_recorder_process_killed_keeps_all_it_flushed_and_sigterm_closes_the_bag(ros, tmp_path):
    from qmacn_msgs.msg import Move
    from rclpy.serialization import deserialize_message

    from qmacn_ros.nodes import qos

    # a deep publisher history: a reliable KEEP_LAST writer drops unacknowledged samples once its history
    # is full, which a loaded machine would otherwise turn into losses that are not the recorder's
    deep = qos.move_qos()
    deep.depth = 1000
    pub = ros.make_node("mover").create_publisher(Move, qos.move_topic(0), deep)
    killed = _start_recorder_process(ros, tmp_path / "killed")
    termed = _start_recorder_process(
        ros, tmp_path / "termed", "-p", "max_file_bytes:=4096", "-p", f"topics:={qos.move_topic(0)}"
    )

    def recorded(bag: Path) -> list:
        if not any(bag.glob("*.mcap")):
            return []
        return [deserialize_message(m.data, Move) for m in read_bag(bag).messages]

    try:
        assert ros.spin_until(lambda: pub.get_subscription_count() == 2, timeout_s=30.0)
        # warm-up messages (step >= 1000) until both recorders have one on disk: discovery has settled
        deadline, warm = time.monotonic() + 20.0, 1000
        while not (recorded(tmp_path / "killed") and recorded(tmp_path / "termed")):
            assert time.monotonic() < deadline, "the recorders never received a message"
            _publish_moves(ros, pub, warm, 1)
            warm += 1
            ros.spin_until(lambda: False, timeout_s=0.3)
        first = _publish_moves(ros, pub, 0, 30)
        deadline = time.monotonic() + 15.0
        while sum(m.step < 1000 for m in recorded(tmp_path / "killed")) < 30 and time.monotonic() < deadline:
            time.sleep(0.1)  # the recorder's flush timer writes them within flush_interval_s
        assert sum(m.step < 1000 for m in recorded(tmp_path / "killed")) == 30
        more = _publish_moves(ros, pub, 30, 10)
        killed.send_signal(signal.SIGKILL)
        assert killed.wait(timeout=30) == -signal.SIGKILL
        deadline = time.monotonic() + 15.0  # SIGTERM only once the other one has them all on disk
        while sum(m.step < 1000 for m in recorded(tmp_path / "termed")) < 40 and time.monotonic() < deadline:
            time.sleep(0.1)
        termed.send_signal(signal.SIGTERM)
        assert termed.wait(timeout=30) == 0, termed.stderr.read()
    finally:
        _stop(killed)
        _stop(termed)
    contents = read_bag(tmp_path / "killed")
    got = [m for m in (deserialize_message(r.data, Move) for r in contents.messages) if m.step < 1000]
    assert got == (first + more)[: len(got)] and len(got) >= 30
    assert not contents.complete and any("no metadata.yaml" in p for p in contents.problems)
    closed = read_bag(tmp_path / "termed")
    assert closed.complete and closed.method == "rosbags"
    assert len(closed.files) >= 2  # split by size, read back as one bag
    assert [
        m for m in (deserialize_message(r.data, Move) for r in closed.messages) if m.step < 1000
    ] == first + more


def test_recorder_rejects_bad_parameters(ros, tmp_path):
    from qmacn_ros.schema import ConfigError

    (tmp_path / "exists").mkdir()
    with pytest.raises(ConfigError, match="bag_path"):
        _recorder(ros, tmp_path / "exists")
    with pytest.raises(ConfigError, match=r"recorder\.flush_interval_s"):
        _recorder(ros, tmp_path / "b1", flush_interval_s=-1.0)
    with pytest.raises(ConfigError, match="topics"):
        _recorder(ros, tmp_path / "b2", topics="relative/name")
    with pytest.raises(ConfigError, match=r"recorder\.compression"):
        _recorder(ros, tmp_path / "b3", compression="lz4")


@pytest.mark.processes
def test_play_cli_republishes_selected_topics_at_the_given_rate(ros, tmp_path):
    run = synthetic_run(n_episodes=2, steps=3, dt_ns=40_000_000)
    write_run(tmp_path / "original", run)
    topics = ["/fleet/users", "/fleet/episode_metrics"]
    recorder = _recorder(ros, tmp_path / "again")
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(ros.domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    )
    cmd = [
        sys.executable,
        "-m",
        "qmacn_ros.nodes.play",
        str(tmp_path / "original"),
        "--rate",
        "2",
        "--topics",
        *topics,
        "--wait-for-subscribers",
        "20",
        "--delay",
        "0.2",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert ros.spin_until(lambda: proc.poll() is not None, timeout_s=60.0)
        assert proc.returncode == 0, proc.stderr.read()
    finally:
        _stop(proc)
    wanted = [r for r in run if r.topic in topics]
    assert ros.spin_until(lambda: sum(recorder.counts.values()) == len(wanted))
    recorder.close()
    again = read_bag(tmp_path / "again").messages
    assert [(m.topic, bytes(m.data)) for m in again] == [(r.topic, bytes(r.cdr())) for r in wanted]
    for o, a in zip(wanted, again, strict=True):
        due = (o.timestamp_ns - wanted[0].timestamp_ns) / 1e9 / 2.0
        assert (a.timestamp_ns - again[0].timestamp_ns) / 1e9 >= due - 0.05


def test_play_cli_rejects_bad_arguments(tmp_path, capsys):
    from qmacn_ros.nodes.play import main as play_main

    write_run(tmp_path / "bag", synthetic_run(n_episodes=1, steps=1))
    assert play_main([str(tmp_path / "missing")]) == 1
    assert play_main([str(tmp_path / "bag"), "--rate", "0"]) == 2
    assert play_main([str(tmp_path / "bag"), "--topics", "/fleet/nope"]) == 2
    err = capsys.readouterr().err
    assert "no such bag" in err and "rate: must be" in err and "not in the bag: /fleet/nope" in err


def test_player_skips_topics_whose_type_is_not_installed(ros, tmp_path):
    from qmacn_ros.bag.typestore import fleet_typestore
    from qmacn_ros.bag.writer import BagWriter, qos_profile
    from qmacn_ros.nodes.play import BagPlayer

    store = fleet_typestore()
    t = store.types
    try:
        import nav_msgs.msg  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("nav_msgs is installed here: no uninstalled type to test with")
    stamp = t["builtin_interfaces/msg/Time"](0, 0)
    odom = t["nav_msgs/msg/Odometry"](
        t["std_msgs/msg/Header"](stamp, "map"),
        "base",
        t["geometry_msgs/msg/PoseWithCovariance"](
            t["geometry_msgs/msg/Pose"](
                t["geometry_msgs/msg/Point"](1.0, 2.0, 3.0),
                t["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0),
            ),
            np.zeros(36),
        ),
        t["geometry_msgs/msg/TwistWithCovariance"](
            t["geometry_msgs/msg/Twist"](
                t["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0), t["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0)
            ),
            np.zeros(36),
        ),
    )
    run = synthetic_run(n_episodes=1, steps=1)
    with BagWriter(tmp_path / "bag") as writer:
        writer.add_topic("/fleet/odom", "nav_msgs/msg/Odometry", [qos_profile()])
        writer.add_topic("/fleet/users", "qmacn_msgs/msg/UserStates", [qos_profile()])
        writer.write("/fleet/odom", 1, store.serialize_cdr(odom, "nav_msgs/msg/Odometry"))
        for r in run:
            if r.topic == "/fleet/users":
                writer.write(r.topic, r.timestamp_ns, r.cdr())
    player = BagPlayer(ros.make_node("player"), read_bag(tmp_path / "bag"))
    assert set(player.publishers) == {"/fleet/users"} and "/fleet/odom" in player.skipped
    assert [m.topic for m in player.messages] == ["/fleet/users"] * 2
