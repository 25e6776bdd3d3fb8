"""The MCAP files as rosbag2 Jazzy writes them (#25 item 6): each file read alone, without metadata.yaml,
by the reference ``mcap`` reader and by rosbags, with type hashes, offered QoS, the ``rosbag2`` record and
the commented schema text; chunk compression none or zstd; bags recorded before this still work."""

from __future__ import annotations

import csv
import json
import os
import shutil
import sys
from pathlib import Path

import pytest
import yaml
from bag_synthetic import QOS, TOPIC_USERS, TYPES, legacy_store, synthetic_run, write_run
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from qmacn_ros.bag import older
from qmacn_ros.bag.analyze import main as analyze_main
from qmacn_ros.bag.reader import read_bag
from qmacn_ros.bag.repair import main as repair_main
from qmacn_ros.bag.typestore import (
    SOURCE_MSG_DIR,
    custom_types,
    fleet_typestore,
    message_definition,
    text_type_hash,
)
from qmacn_ros.bag.writer import BagWriter, BagWriterConfig, qos_profile
from qmacn_ros.interface import topics

ROOT = Path(__file__).resolve().parents[1]
OLD_BAG = Path(__file__).resolve().parent / "data" / "bag_before_25"  # written by the writer of 1da724b
# where rosidl installed the .msg files: qmacn_msgs, the wheels' prefix, and every ament prefix (tf2_msgs:
# the workspace's or a system ROS's)
SHARES = [ROOT / "install" / "qmacn_msgs" / "share", Path(sys.prefix) / "share",
          *(Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p)]


def _rosidl_hashes() -> dict[str, str]:
    """RIHS01 hashes as rosidl generated them (``share/<pkg>/msg/<Name>.json``), by type name."""
    hashes: dict[str, str] = {}
    for share in SHARES:
        for path in share.glob("*/msg/*.json"):
            for entry in json.loads(path.read_text()).get("type_hashes", []):
                hashes.setdefault(entry["type_name"], entry["hash_string"])
    if "qmacn_msgs/msg/UavState" not in hashes:
        pytest.skip("qmacn_msgs not built (scripts/setup.sh)")
    return hashes


def _files(bag: Path) -> list[Path]:
    return sorted(bag.glob("*.mcap"), key=lambda f: int(f.stem.rsplit("_", 1)[1]))


# what rosbag2_storage's YAML decoder reads from a version 9 BagMetadata (rosbag2_storage/yaml.hpp)
BAG_KEYS = {"version", "storage_identifier", "duration", "starting_time", "message_count",
            "topics_with_message_count", "compression_format", "compression_mode", "relative_file_paths",
            "files", "custom_data", "ros_distro"}
TOPIC_KEYS = {"name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"}
QOS_KEYS = {"history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions"}


def _check_qos(profiles: list, topic: str) -> None:
    reliability, durability, depth = QOS[topic]
    assert len(profiles) == 1 and set(profiles[0]) == QOS_KEYS
    assert (profiles[0]["reliability"], profiles[0]["durability"], profiles[0]["depth"]) == (
        reliability, durability, depth)


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_each_mcap_file_alone_is_read_by_mcap_and_rosbags_with_hashes_and_qos(tmp_path, compression):
    hashes = _rosidl_hashes()
    run = synthetic_run(n_episodes=8, steps=6, n_users=10)
    bag = tmp_path / "bag"
    write_run(bag, run, BagWriterConfig(max_file_bytes=48_000, flush_bytes=2048, compression=compression))
    (bag / "metadata.yaml").unlink()  # each file on its own
    files = _files(bag)
    assert len(files) >= 2
    seen_mcap, seen_rosbags = [], []
    for index, file in enumerate(files):
        with file.open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            assert {c.compression for c in summary.chunk_indexes} == {"zstd" if compression == "zstd" else ""}
            for channel in summary.channels.values():
                schema = summary.schemas[channel.schema_id]
                assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
                assert channel.metadata["topic_type_hash"] == hashes[schema.name]
                _check_qos(yaml.safe_load(channel.metadata["offered_qos_profiles"]), channel.topic)
            records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
            assert len(records) == 2  # written on opening and on closing the file, as rosbag2 does
            meta = yaml.safe_load(records[-1].metadata["serialized_metadata"])
            assert set(meta) == BAG_KEYS
            assert (meta["version"], meta["storage_identifier"], meta["ros_distro"]) == (9, "mcap", "jazzy")
            assert meta["relative_file_paths"] == [f.name for f in files[: index + 1]]
            assert meta["files"][-1]["message_count"] == summary.statistics.message_count
            assert meta["compression_format"] == meta["compression_mode"] == ""  # storage-level chunks
            for entry in meta["topics_with_message_count"]:
                t = entry["topic_metadata"]
                assert set(t) == TOPIC_KEYS and t["type_description_hash"] == hashes[t["type"]]
                _check_qos(t["offered_qos_profiles"], t["name"])
            assert meta["message_count"] == sum(e["message_count"] for e in meta["topics_with_message_count"])
            seen_mcap += [(ch.topic, m.log_time, m.data, decoded) for _, ch, m, decoded
                          in reader.iter_decoded_messages(log_time_order=False)]
        with AnyReader([file]) as reader:  # a single .mcap file: no metadata.yaml involved
            for c in reader.connections:
                assert [(q.reliability.name.lower(), q.durability.name.lower(), q.depth)
                        for q in c.ext.offered_qos_profiles] == [QOS[c.topic]]
                assert "#" in c.msgdef.data  # the .msg comments
                # rosbags builds its types from the file's definitions alone: they hash as rosidl's
                assert reader.typestore.hash_rihs01(c.msgtype) == hashes[c.msgtype]
            seen_rosbags += [(c.topic, t, bytes(raw), reader.deserialize(raw, c.msgtype))
                             for c, t, raw in reader.messages()]
    expected = [(r.topic, r.timestamp_ns, r.cdr()) for r in run]
    assert [m[:3] for m in seen_mcap] == expected
    assert [m[:3] for m in seen_rosbags] == expected
    for (_, _, _, by_mcap), (_, _, _, by_rosbags), r in zip(seen_mcap, seen_rosbags, run, strict=True):
        assert by_mcap.header.stamp.nanosec == by_rosbags.header.stamp.nanosec == r.msg.header.stamp.nanosec
        if r.topic == TOPIC_USERS:
            assert by_mcap.reward == by_rosbags.reward == r.msg.reward
    assert read_bag(bag).method == "salvage"  # without metadata.yaml the project's reader still reads all
    assert [m.data for m in read_bag(bag).messages] == [r.cdr() for r in run]


def test_schema_text_is_rosbag2s_full_text_with_comments():
    """``ros2 bag record``'s text: the installed .msg verbatim, dependencies depth first in sorted order."""
    hashes = _rosidl_hashes()
    store = fleet_typestore()
    for msgtype in sorted({row.msgtype for row, _ in topics.fleet_topics(2, topics.NAMESPACE).values()}):
        text, digest = message_definition(store, msgtype)
        package, _, name = msgtype.split("/")
        own = next(f for s in SHARES if (f := s / package / "msg" / f"{name}.msg").exists())
        assert text.startswith(own.read_text()), msgtype
        assert digest == text_type_hash(text, msgtype) == hashes[msgtype], msgtype
    text, _ = message_definition(store, "qmacn_msgs/msg/UavState")
    assert "float64 residual_energy_j         # joules left in the battery, e_m" in text
    delimiters = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert delimiters == ["MSG: geometry_msgs/Point", "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n# Standard metadata" in text


def test_a_typestore_with_another_definition_gets_its_own_text():
    """Re-recording an old bag (UserStates before reward/overlap): the installed .msg would lie about the
    data, so the text is generated from the old definition, and the hash is the old type's."""
    old = legacy_store()
    text, digest = message_definition(old, "qmacn_msgs/msg/UserStates")
    assert "reward" not in text and digest == old.hash_rihs01("qmacn_msgs/msg/UserStates")
    assert digest != fleet_typestore().hash_rihs01("qmacn_msgs/msg/UserStates")
    assert text_type_hash(text, "qmacn_msgs/msg/UserStates") == digest


def _old_bag(tmp_path: Path) -> Path:
    bag = tmp_path / "bag_before_25"
    shutil.copytree(OLD_BAG, bag)
    return bag


def test_bags_recorded_before_this_change_still_analyze_repair_and_continue(tmp_path):
    bag = _old_bag(tmp_path)
    old = read_bag(bag)
    assert old.complete and old.method == "rosbags" and len(old.messages) == 56
    with (bag / "bag_before_25_0.mcap").open("rb") as fh:  # the old layout: no rosbag2 record, no hashes
        summary = make_reader(fh).get_summary()
        assert all("topic_type_hash" not in c.metadata for c in summary.channels.values())
    assert analyze_main([str(bag), "--out", str(tmp_path / "out_old")]) == 0
    # repaired (rewritten by the new writer) it carries the same messages, now with hashes and records
    assert repair_main([str(bag), str(tmp_path / "fixed")]) == 0
    fixed = read_bag(tmp_path / "fixed")
    assert [(m.topic, m.timestamp_ns, m.data) for m in fixed.messages] == [
        (m.topic, m.timestamp_ns, m.data) for m in old.messages]
    (fixed_file,) = _files(tmp_path / "fixed")
    with fixed_file.open("rb") as fh:
        reader = make_reader(fh)
        assert all(c.metadata["topic_type_hash"].startswith("RIHS01_")
                   for c in reader.get_summary().channels.values())
        assert [m.name for m in reader.iter_metadata()] == ["rosbag2", "rosbag2"]
    assert analyze_main([str(tmp_path / "fixed"), "--out", str(tmp_path / "out_fixed")]) == 0
    old_rows = list(csv.DictReader((tmp_path / "out_old" / "episodes.csv").open()))
    assert list(csv.DictReader((tmp_path / "out_fixed" / "episodes.csv").open())) == old_rows
    # an old bag whose last file was cut (its recorder killed) is continued by a new writer
    last = bag / "bag_before_25_1.mcap"
    last.write_bytes(last.read_bytes()[:-600])  # the summary and footer lost
    (bag / "metadata.yaml").unlink()
    with BagWriter(bag, append=True) as writer:
        assert writer.continued and "closed again" in writer.continued[0]
        for topic, msgtype in TYPES.items():
            writer.add_topic(topic, msgtype, [qos_profile(*QOS[topic])])
    continued = read_bag(bag)
    assert continued.complete and [m.data for m in continued.messages] == [m.data for m in old.messages]
    with last.open("rb") as fh:  # the rewritten file: a rosbag2 record and the hashes filled in
        summary = make_reader(fh).get_summary()
        assert [m.name for m in make_reader(fh).iter_metadata()] == ["rosbag2"]
        hashes = _rosidl_hashes()
        for c in summary.channels.values():  # each the hash of the file's own (old) definition
            schema = summary.schemas[c.schema_id]
            assert c.metadata["topic_type_hash"] == text_type_hash(schema.data.decode(), schema.name)
            # rosidl's where the type is unchanged since; Experience has terminated/truncated since #24,
            # EpisodeMetrics a signature since #26
            unchanged = c.topic not in (topics.EXPERIENCE.name(), topics.EPISODE_METRICS.name())
            assert (c.metadata["topic_type_hash"] == hashes[schema.name]) == unchanged
    # the continued bag (old and new definitions of Experience in its files) is read file by file
    assert continued.method == "rosbags" and not continued.problems
    assert analyze_main([str(bag), "--out", str(tmp_path / "out_continued")]) == 0
    assert list(csv.DictReader((tmp_path / "out_continued" / "episodes.csv").open())) == old_rows


def test_an_old_bags_experiences_read_as_terminated_truncated():
    """Experience before #24 had ``done`` (any end) and ``terminal`` where it has ``truncated`` and
    ``terminated`` now: qmacn-play republishes the recorded bytes as today's type, so the same bytes
    read as today's Experience give truncated = done, terminated = terminal, from which the learner
    derives the same episode ends and bootstrap flags as before."""
    old = read_bag(OLD_BAG)
    experiences = [m for m in old.messages if m.topic == topics.EXPERIENCE.name()]
    assert len(experiences) == 8
    new = fleet_typestore()
    ends = []
    for message in experiences:
        was, now = old.decode(message), new.deserialize_cdr(message.data, message.msgtype)
        assert not hasattr(was, "truncated") and not hasattr(now, "done")
        assert (now.truncated, now.terminated) == (was.done, was.terminal)
        assert (now.episode, now.step, now.reward) == (was.episode, was.step, was.reward)
        assert now.env_digest == was.profile_digest == older.field(was, "env_digest") == ""
        ends.append(now.terminated or now.truncated)
    assert ends == [False, False, False, True] * 2  # two training episodes of 4 steps


def test_the_env_digest_of_messages_recorded_before_the_rename():
    """Observation, Experience and ActorParameters held the environment digest as ``profile_digest``
    before #24, in the place and of the type of today's ``env_digest``: bytes of the old definitions read as
    today's types (what qmacn-play republishes) carry the same digest as ``env_digest`` and every other field
    unchanged, and ``bag.older.field`` finds it by today's name in a message decoded with either."""
    import numpy as np
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    names = ("Observation", "Experience", "ActorParameters")
    old_store = get_typestore(Stores.ROS2_JAZZY)
    old_types = dict(custom_types())
    for name in names:
        text = (SOURCE_MSG_DIR / f"{name}.msg").read_text()
        assert text.count("\nstring env_digest ") == 1
        old_types.update(get_types_from_msg(text.replace("\nstring env_digest ", "\nstring profile_digest "),
                                            f"qmacn_msgs/msg/{name}"))
    old_store.register(old_types)
    t = old_store.types
    header = t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](3, 4), "map")
    f32, u8 = (lambda *v: np.array(v, np.float32)), (lambda *v: np.array(v, np.uint8))
    digest, signature = "0123456789abcdef", u8(*range(48))
    messages = {
        "Observation": dict(header=header, episode=2, step=7, uav_id=1, values=f32(0.5, 1.5), alive=True,
                            explore=False, epsilon=0.25),
        "Experience": dict(header=header, episode=2, step=7, num_uavs=2, obs_dim=1, state=f32(1, 2),
                           observations=f32(3, 4), actions=u8(0, 4), reward=0.75, next_state=f32(5, 6),
                           next_observations=f32(7, 8), truncated=True, terminated=False),
        "ActorParameters": dict(header=header, version=9, uav_id=1, architecture="qnn", values=f32(1, 2, 3),
                                names=["w"], ranks=u8(1), shape_dims=np.array([3], np.uint32), checksum=77),
    }
    new_store = fleet_typestore()
    for name, fields in messages.items():
        msgtype = f"qmacn_msgs/msg/{name}"
        was = t[msgtype](**fields, profile_digest=digest, signature=signature)
        now = new_store.deserialize_cdr(old_store.serialize_cdr(was, msgtype), msgtype)
        assert not hasattr(now, "profile_digest") and not hasattr(was, "env_digest")
        assert now.env_digest == older.field(now, "env_digest") == older.field(was, "env_digest") == digest
        for key, value in fields.items():
            if key != "header":
                assert np.array_equal(getattr(now, key), value), (name, key)
        assert np.array_equal(now.signature, signature)
        # today's type against the recorded one: the definitions differ (the type hash), the bytes do not
        assert new_store.hash_rihs01(msgtype) != old_store.hash_rihs01(msgtype)
        assert new_store.serialize_cdr(now, msgtype) == old_store.serialize_cdr(was, msgtype)
    assert older.field(now, "no_such_field", "x") == "x"


def test_compression_is_validated_and_zstd_is_smaller(tmp_path):
    from qmacn_ros.schema import ConfigError, build

    with pytest.raises(ConfigError, match=r"recorder\.compression"):
        build(BagWriterConfig, {"compression": "lz4"}, "recorder")
    run = synthetic_run(n_episodes=4, steps=10, n_users=20)
    sizes = {}
    for compression in ("none", "zstd"):
        write_run(tmp_path / compression, run, BagWriterConfig(compression=compression))
        sizes[compression] = sum(f.stat().st_size for f in _files(tmp_path / compression))
        assert [m.data for m in read_bag(tmp_path / compression).messages] == [r.cdr() for r in run]
    assert sizes["zstd"] < 0.6 * sizes["none"]


def test_fleet_yaml_recorder_section_is_valid_and_the_writer_defaults():
    from qmacn_ros.schema import build

    section = yaml.safe_load((ROOT / "config" / "fleet.yaml").read_text())["recorder"]["ros__parameters"]
    section = {k: v for k, v in section.items() if not k.startswith("diagnostics_")}  # test_fleet_diagnostics
    assert build(BagWriterConfig, section, "recorder") == BagWriterConfig()
    assert BagWriterConfig().compression == "zstd"
