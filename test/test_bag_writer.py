"""BagWriter: rosbag2 v9 + MCAP readable by rosbags and by the reference MCAP reader, splits, flushes."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import yaml
from bag_synthetic import TYPES, synthetic_run, write_run
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from qmacn_ros.bag.reader import read_bag
from qmacn_ros.bag.salvage import salvage_mcap
from qmacn_ros.bag.typestore import custom_types, fleet_typestore, normalize_type_name
from qmacn_ros.bag.writer import BagWriter, BagWriterConfig, qos_profile
from qmacn_ros.schema import ConfigError, build


def test_every_qmacn_msgs_type_is_registered():
    names = {p.stem for p in Path(__file__).resolve().parents[1].joinpath("msg_defs", "msg").glob("*.msg")}
    assert {n.split("/")[-1] for n in custom_types()} >= names
    assert "visualization_msgs/msg/MarkerArray" in fleet_typestore().fielddefs


def test_type_names_are_normalised_and_bad_ones_rejected():
    assert normalize_type_name("qmacn_msgs/Move") == "qmacn_msgs/msg/Move"
    assert normalize_type_name("/qmacn_msgs/msg/Move") == "qmacn_msgs/msg/Move"
    with pytest.raises(ValueError, match="message type"):
        normalize_type_name("Move")


def test_rosbags_reads_metadata_and_decodes_custom_types(tmp_path):
    run = synthetic_run(n_episodes=2, steps=4)
    write_run(tmp_path / "bag", run)
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == len(run)
    assert {t["topic_metadata"]["name"] for t in meta["topics_with_message_count"]} == set(TYPES)
    with AnyReader([tmp_path / "bag"]) as reader:  # definitions come from the bag only
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    assert [(topic, t) for topic, t, _ in got] == [(r.topic, r.timestamp_ns) for r in run]
    for (_, _, msg), r in zip(got, run, strict=True):
        if r.topic == "/fleet/users":
            np.testing.assert_array_equal(msg.serving_uav, r.msg.serving_uav)
            np.testing.assert_array_equal(msg.qos, r.msg.qos)
            assert msg.positions[2].x == r.msg.positions[2].x
        assert msg.episode == r.msg.episode


def test_reference_mcap_reader_decodes_with_embedded_definitions(tmp_path):
    run = synthetic_run(n_episodes=1, steps=3)
    write_run(tmp_path / "bag", run)
    (mcap_file,) = (tmp_path / "bag").glob("*.mcap")
    with mcap_file.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(run)
        decoded = list(reader.iter_decoded_messages())
    assert [d[1].topic for d in decoded] == [r.topic for r in run]
    metrics = [m for _, ch, _, m in decoded if ch.topic == "/fleet/episode_metrics"]
    assert metrics[0].mode == "training" and metrics[0].steps == 3
    assert list(metrics[0].energy_consumed_j) == list(run[-1].msg.energy_consumed_j)
    schemas = {s.name: s.encoding for s in summary.schemas.values()}
    assert schemas["qmacn_msgs/msg/UserStates"] == "ros2msg"
    # every chunk CRC checks out when streamed
    records = list(StreamReader(io.BytesIO(mcap_file.read_bytes()), validate_crcs=True).records)
    assert len(records) > len(summary.chunk_indexes)


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_split_by_size_keeps_every_message_in_order(tmp_path, compression):
    # each file carries about 21 KB of schemas (the commented definitions, twice) and rosbag2 records
    run = synthetic_run(n_episodes=12, steps=10, n_users=20)
    limit = 65536
    write_run(tmp_path / "bag", run, BagWriterConfig(max_file_bytes=limit, flush_bytes=4096,
                                                     compression=compression))
    files = sorted((tmp_path / "bag").glob("*.mcap"), key=lambda f: int(f.stem.split("_")[-1]))
    assert len(files) >= 2
    assert all(f.stat().st_size <= limit for f in files)
    assert sum(f.stat().st_size for f in files[:-1]) > 0.85 * limit * (len(files) - 1)  # filled up
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [f"bag_{i}.mcap" for i in range(len(files))]
    assert sum(f["message_count"] for f in meta["files"]) == len(run)
    contents = read_bag(tmp_path / "bag")
    assert contents.method == "rosbags" and contents.complete
    assert [m.data for m in contents.messages] == [r.cdr() for r in run]


def test_split_by_duration(tmp_path):
    run = synthetic_run(n_episodes=2, steps=5, dt_ns=100_000_000)  # 10 messages per second
    write_run(tmp_path / "bag", run, BagWriterConfig(max_file_duration_s=1.0))
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    for f in meta["files"]:
        assert f["duration"]["nanoseconds"] <= 1_000_000_000
    span = run[-1].timestamp_ns - run[0].timestamp_ns
    assert len(meta["files"]) >= span // 1_000_000_000
    assert [m.timestamp_ns for m in read_bag(tmp_path / "bag").messages] == [r.timestamp_ns for r in run]


def _move_writer(path, clock, **config):
    store = fleet_typestore()
    t = store.types
    writer = BagWriter(path, BagWriterConfig(**config), clock=clock)
    writer.add_topic("/fleet/uav_0/move", "qmacn_msgs/Move", [qos_profile()])

    def write(i: int) -> None:
        msg = t["qmacn_msgs/msg/Move"](
            t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](0, i), "map"),
            0,
            i,
            0,
            i % 5,
            0,
            np.zeros(0, dtype=np.float32),
            False,
            np.zeros(0, dtype=np.uint8),  # signature
        )
        writer.write("/fleet/uav_0/move", 1000 + i, store.serialize_cdr(msg, "qmacn_msgs/msg/Move"))

    return writer, write


def _moves(n: int) -> list[bytes]:
    store = fleet_typestore()
    t = store.types
    return [store.serialize_cdr(t["qmacn_msgs/msg/Move"](
        t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](0, i), "map"), 0, i, 0, i % 5, 0,
        np.zeros(0, dtype=np.float32), False, np.zeros(0, dtype=np.uint8)), "qmacn_msgs/msg/Move")
        for i in range(n)]


@pytest.mark.parametrize("config", [BagWriterConfig(),
                                    BagWriterConfig(max_file_bytes=30000, flush_bytes=2048,
                                                    compression="none")])
def test_a_batch_is_written_in_order_with_its_one_stamp(tmp_path, config):
    moves = _moves(300)
    users = next(r.cdr() for r in synthetic_run(n_episodes=1, steps=1) if r.topic == "/fleet/users")
    writer = BagWriter(tmp_path / "bag", config)
    writer.add_topic("/fleet/uav_0/move", "qmacn_msgs/Move", [qos_profile()])
    writer.add_topic("/fleet/users", "qmacn_msgs/UserStates", [qos_profile()])
    writer.write_batch("/fleet/uav_0/move", 5000, moves[:200])
    writer.write_batch("/fleet/uav_0/move", 9000, [])
    writer.write("/fleet/users", 6000, users)
    writer.write_batch("/fleet/uav_0/move", 7000, moves[200:])
    assert writer.written == 301
    writer.close()
    contents = read_bag(tmp_path / "bag")
    assert contents.method == "rosbags" and contents.complete
    got = [(m.topic, m.timestamp_ns, m.data) for m in contents.messages]
    assert got == ([("/fleet/uav_0/move", 5000, moves[i]) for i in range(200)]  # in arrival order
                   + [("/fleet/users", 6000, users)]
                   + [("/fleet/uav_0/move", 7000, moves[200 + i]) for i in range(100)])
    files = sorted((tmp_path / "bag").glob("*.mcap"))
    assert (len(files) > 1) == bool(config.max_file_bytes)
    assert all(f.stat().st_size <= config.max_file_bytes for f in files if config.max_file_bytes)
    sequences = []
    for file in files:  # the reference reader: CRCs, statistics, each channel's sequence numbers
        with file.open("rb") as fh:
            reader = make_reader(fh)
            stats = reader.get_summary().statistics
            messages = list(reader.iter_messages())
        assert stats.message_count == len(messages)
        assert stats.message_start_time == min(m.log_time for _, _, m in messages)
        assert stats.message_end_time == max(m.log_time for _, _, m in messages)
        sequences += [m.sequence for _, ch, m in messages if ch.topic == "/fleet/uav_0/move"]
        list(StreamReader(io.BytesIO(file.read_bytes()), validate_crcs=True).records)
    if not config.max_file_bytes:
        assert sequences == list(range(300))


def test_flush_interval_bounds_what_reaches_the_file(tmp_path):
    now = [0.0]
    writer, write = _move_writer(tmp_path / "bag", lambda: now[0], flush_interval_s=1.0)
    for i in range(25):  # one message every 0.1 s: flushes when i = 10 and i = 20
        now[0] = i * 0.1 + 1e-9
        write(i)
        on_disk = salvage_mcap(tmp_path / "bag" / "bag_0.mcap")
        flushed = 0 if i < 10 else (11 if i < 20 else 21)
        assert len(on_disk.messages) == flushed, i
    now[0] = 10.0
    writer.tick()  # an idle recorder's timer flushes the rest
    assert len(salvage_mcap(tmp_path / "bag" / "bag_0.mcap").messages) == 25
    writer.close()


def test_flush_bytes_triggers_a_flush(tmp_path):
    writer, write = _move_writer(tmp_path / "bag", lambda: 0.0, flush_bytes=500)
    write(0)
    assert salvage_mcap(tmp_path / "bag" / "bag_0.mcap").messages == []
    for i in range(1, 10):
        write(i)
    assert len(salvage_mcap(tmp_path / "bag" / "bag_0.mcap").messages) > 0
    writer.close()


def test_writer_rejects_bad_use(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / "exists")
    writer = BagWriter(tmp_path / "bag")
    with pytest.raises(KeyError, match="not registered"):
        writer.write("/fleet/nothing", 0, b"")
    with pytest.raises(ValueError, match="absolute"):
        writer.add_topic("fleet/x", "qmacn_msgs/Move")
    with pytest.raises(KeyError, match="not known"):
        writer.add_topic("/fleet/x", "qmacn_msgs/NoSuchType")
    writer.add_topic("/fleet/x", "qmacn_msgs/Move")
    with pytest.raises(ValueError, match="already recorded"):
        writer.add_topic("/fleet/x", "qmacn_msgs/UavState")
    writer.close()
    with pytest.raises(RuntimeError, match="closed"):
        writer.write("/fleet/x", 0, b"")


@pytest.mark.parametrize(
    ("values", "key"),
    [
        ({"flush_interval_s": 0}, "recorder.flush_interval_s"),
        ({"max_file_bytes": 100}, "max_file_bytes"),
        ({"flush_bytes": -1}, "recorder.flush_bytes"),
        ({"max_file_duration_s": float("nan")}, "recorder.max_file_duration_s"),
    ],
)
def test_writer_config_is_validated(values, key):
    with pytest.raises(ConfigError, match=key):
        build(BagWriterConfig, values, "recorder")


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_size_projection_matches_the_closed_file(tmp_path, compression):
    """Exact without compression, an upper bound with zstd; also for one more message and a record."""
    from qmacn_ros.bag.mcap import McapFile, metadata_record_bytes

    record = {"serialized_metadata": "version: 9\n"}
    for n_messages, flush_every in ((0, 1), (1, 1), (7, 3), (12, 100), (3, 100)):
        for extra in (None, 0, 1):  # after one more message on channel 0 or 1 (the latter maybe new)
            path = tmp_path / f"f{n_messages}_{flush_every}_{extra}.mcap"
            f = McapFile(path, compression=compression)
            f.add_metadata("rosbag2", record)
            schema = f.add_schema("pkg/msg/T", "ros2msg", "uint8 x")
            channels = [f.add_channel(schema, f"/t{i}", "cdr", {"k": "v"}) for i in range(2)]
            for i in range(n_messages):
                f.write_message(channels[0 if i < 3 else i % 2], i, b"\x00\x01\x00\x00" + bytes(i))
                if i % flush_every == flush_every - 1:
                    f.flush()
            extra_id = None if extra is None else channels[extra]
            projected = f.size_if_closed(extra_id, 50, metadata_record_bytes("rosbag2", record))
            if extra is not None:
                f.write_message(extra_id, 99, bytes(50))
            f.add_metadata("rosbag2", record)
            f.close()
            actual = path.stat().st_size
            assert projected == actual if compression == "none" else projected >= actual, path.name


def test_type_hashes_equal_the_rosidl_generated_ones():
    """ros2 bag and rclpy check RIHS01 hashes: ours must be the ones rosidl computed for qmacn_msgs."""
    import json

    share = Path(__file__).resolve().parents[1] / "install" / "qmacn_msgs" / "share" / "qmacn_msgs" / "msg"
    if not any(share.glob("*.json")):
        pytest.skip("qmacn_msgs not built (scripts/setup.sh)")
    store = fleet_typestore()
    for path in sorted(share.glob("*.json")):
        name = f"qmacn_msgs/msg/{path.stem}"
        hashes = {h["type_name"]: h["hash_string"] for h in json.loads(path.read_text())["type_hashes"]}
        assert store.hash_rihs01(name) == hashes[name], name


def test_a_restarted_writer_continues_the_bag_in_a_new_file(tmp_path):
    """The first writer dies after a flush (no footer, no metadata); the next closes its file and goes on."""
    from bag_synthetic import QOS

    run = synthetic_run(n_episodes=2, steps=4)
    half = len(run) // 2
    first = BagWriter(tmp_path / "bag", BagWriterConfig(flush_bytes=1))
    for topic, msgtype in TYPES.items():
        first.add_topic(topic, msgtype, [qos_profile(*QOS[topic])])
    for r in run[:half]:
        first.write(r.topic, r.timestamp_ns, r.cdr())
    with (tmp_path / "bag" / "bag_0.mcap").open("ab") as fh:
        fh.write(b"\x05\x40\x00\x00")  # a half-written record: the process died while writing
    del first  # never closed, as after SIGKILL
    assert not salvage_mcap(tmp_path / "bag" / "bag_0.mcap").complete
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / "bag")
    with BagWriter(tmp_path / "bag", append=True) as second:
        assert second.continued and "closed again" in second.continued[0]
        for topic, msgtype in TYPES.items():
            second.add_topic(topic, msgtype, [qos_profile(*QOS[topic])])
        for r in run[half:]:
            second.write(r.topic, r.timestamp_ns, r.cdr())
    assert sorted(p.name for p in (tmp_path / "bag").glob("*.mcap")) == ["bag_0.mcap", "bag_1.mcap"]
    assert all(salvage_mcap(p).complete for p in (tmp_path / "bag").glob("*.mcap"))
    contents = read_bag(tmp_path / "bag")
    assert contents.complete and contents.method != "salvage"
    assert [(m.topic, m.timestamp_ns, m.data) for m in contents.messages] == [
        (r.topic, r.timestamp_ns, r.cdr()) for r in run]
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == len(run) and len(meta["files"]) == 2
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {topic: sum(r.topic == topic for r in run) for topic in TYPES}
