"""The live view in Foxglove (docs/fleet.md "Live view in Foxglove"): the bridge's pure parts, and a
WebSocket client that receives and decodes live fleet messages from ``scripts/fleet.sh --foxglove``."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from foxglove_client import MESSAGE_DATA, collect, parse_frame
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from qmacn_ros.bag.typestore import fleet_typestore, message_definition
from qmacn_ros.fleet.foxglove import Demand, FoxgloveSettings, channel_schema, table_qos
from qmacn_ros.schema import ConfigError, build

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "fleet.sh"
EXE = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros" / "foxglove_bridge"


def decode(channel: dict, payload: bytes) -> object:
    """``payload`` decoded with mcap_ros2 against the channel's advertised schema, as Foxglove would."""
    schema = Schema(id=1, name=channel["schemaName"], encoding=channel["schemaEncoding"],
                    data=channel["schema"].encode())
    return DecoderFactory().decoder_for(channel["encoding"], schema)(bytes(payload))


# -- pure parts -------------------------------------------------------------------------------------------
def test_a_custom_type_has_the_bag_writers_schema_with_the_msg_comments():
    schema = channel_schema("qmacn_msgs/UavState")
    assert schema.name == "qmacn_msgs/msg/UavState" and schema.encoding == "ros2msg"
    assert schema.text == message_definition(fleet_typestore(), "qmacn_msgs/msg/UavState")[0]
    msg = (ROOT / "msg_defs" / "msg" / "UavState.msg").read_text()
    assert schema.text.startswith(msg)  # the .msg file verbatim, comments (units, frames) included
    assert "MSG: geometry_msgs/Point" in schema.text and "MSG: std_msgs/Header" in schema.text


def test_a_standard_type_has_the_installed_msg_text_and_its_dependencies():
    schema = channel_schema("nav_msgs/msg/Odometry")
    installed = Path(sys.prefix) / "share" / "nav_msgs" / "msg" / "Odometry.msg"
    assert schema.text.startswith(installed.read_text())
    for dep in ("geometry_msgs/PoseWithCovariance", "geometry_msgs/TwistWithCovariance", "std_msgs/Header",
                "builtin_interfaces/Time"):
        assert f"\nMSG: {dep}\n" in schema.text


def test_a_type_without_a_definition_has_no_schema():
    assert channel_schema("no_such_pkg/msg/Nothing") is None


def _channel(msgtype: str) -> dict:
    schema = channel_schema(msgtype)
    return {"schemaName": schema.name, "schemaEncoding": schema.encoding, "schema": schema.text,
            "encoding": "cdr"}


def test_the_schemas_decode_messages_of_their_types():
    """The advertised text is all a ros2msg decoder needs (as the Foxglove app), custom and standard types."""
    store = fleet_typestore()
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=5, nanosec=7)
    header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="map")
    point = t["geometry_msgs/msg/Point"]
    state = t["qmacn_msgs/msg/UavState"](
        header=header, episode=1, step=7, uav_id=3, true_position=point(x=12.5, y=1.0, z=100.0),
        gps_position=point(x=12.0, y=1.5, z=100.0), altitude_m=100.0, residual_energy_j=5.0e4,
        battery_fraction=0.25, alive=True)
    live = decode(_channel("qmacn_msgs/msg/UavState"), store.serialize_cdr(state, "qmacn_msgs/msg/UavState"))
    assert (live.header.stamp.sec, live.header.frame_id) == (5, "map")
    assert (live.episode, live.step, live.uav_id) == (1, 7, 3)
    assert (live.true_position.x, live.gps_position.y, live.battery_fraction, live.alive) == (12.5, 1.5, 0.25,
                                                                                              True)
    status = t["std_msgs/msg/UInt64MultiArray"](
        layout=t["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
        data=np.array([3, 2**63], np.uint64))
    live = decode(_channel("std_msgs/msg/UInt64MultiArray"),
                  store.serialize_cdr(status, "std_msgs/msg/UInt64MultiArray"))
    assert list(live.data) == [3, 2**63]
    empty = t["visualization_msgs/msg/MarkerArray"](markers=[])
    assert decode(_channel("visualization_msgs/msg/MarkerArray"),
                  store.serialize_cdr(empty, "visualization_msgs/msg/MarkerArray")).markers == []


def test_table_topics_get_the_tables_qos_and_others_none():
    move = table_qos("/fleet/uav_2/move")
    assert (move.reliability, move.durability, move.depth) == ("reliable", "transient_local", 100)
    params = table_qos("/fleet/actor_parameters")  # a depth of one packet per UAV: the latest one here
    assert (params.durability, params.depth) == ("transient_local", 1)
    assert table_qos("/fleet/uav_states").depth == 1000
    assert table_qos("/rosout") is None and table_qos("/fleet/not_a_topic") is None


def test_demand_counts_clients_per_topic():
    demand = Demand()
    demand.subscribe("/a")
    demand.subscribe("/a")
    demand.subscribe("/b")
    assert demand.changes(set()) == (["/a", "/b"], [])
    demand.unsubscribe("/a")
    assert demand.wanted() == {"/a", "/b"}  # one client still wants it
    demand.unsubscribe("/a")
    demand.unsubscribe("/c")  # never subscribed: nothing happens
    assert demand.changes({"/a", "/b"}) == ([], ["/a"])


def test_settings_validate_and_filter():
    s = FoxgloveSettings()
    assert (s.host, s.port) == ("127.0.0.1", 8765)  # loopback by default
    assert s.forwards("/fleet/uav_states") and s.forwards("/clock") and not s.forwards("/parameter_events")
    only = build(FoxgloveSettings, {"topics": "/tf, /clock", "exclude": ""})
    assert only.forwards("/tf") and not only.forwards("/fleet/markers") and only.forwards("/clock")
    with pytest.raises(ConfigError, match="topics"):
        build(FoxgloveSettings, {"topics": "fleet/markers"})
    with pytest.raises(ConfigError, match="port"):
        build(FoxgloveSettings, {"port": 70000})
    with pytest.raises(ConfigError, match="host"):
        build(FoxgloveSettings, {"host": " "})


def test_fleet_yaml_section_is_valid_and_the_defaults():
    fleet_yaml = yaml.safe_load((ROOT / "config" / "fleet.yaml").read_text())
    section = fleet_yaml["foxglove_bridge"]["ros__parameters"]
    assert build(FoxgloveSettings, section) == FoxgloveSettings()


def test_frame_parser_reads_the_message_data_layout():
    frame = bytes([MESSAGE_DATA]) + (7).to_bytes(4, "little") + (123456789).to_bytes(8, "little") + b"xyz"
    assert parse_frame(frame) == (7, 123456789, b"xyz")
    with pytest.raises(ValueError):
        parse_frame(b"\x02" + bytes(12))


def test_the_option_is_in_the_usage_text():
    usage = subprocess.run(["bash", str(SCRIPT), "--help"], capture_output=True, text=True, check=True).stdout
    assert "--foxglove [PORT]" in usage
    bad = subprocess.run(["bash", str(SCRIPT), "--foxglove", "70000"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--foxglove PORT" in bad.stderr


# -- a live fleet ------------------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.processes
@pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")
def test_a_websocket_client_receives_and_decodes_live_fleet_messages(tmp_path, reaper):
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    fleet = subprocess.Popen(
        ["bash", str(SCRIPT), "--out", str(tmp_path / "run"), "--timeout", "240", "--no-record",
         "--training", "0", "--inference", "1", "--max-steps", "60", "--step-period", "0.25",
         "--foxglove", str(port)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)
    reaper.append(fleet)
    wanted = ["/fleet/uav_states", "/fleet/markers"]
    try:
        got = collect(f"ws://127.0.0.1:{port}", wanted, count=8, timeout_s=200,
                      alive=lambda: fleet.poll() is None)
    except OSError:
        got = None
    finally:
        if fleet.poll() is None:
            os.killpg(fleet.pid, signal.SIGINT)
        log, _ = fleet.communicate(timeout=60)
    assert got is not None and f"ws://127.0.0.1:{port}" in log, log
    for topic, channel in got.channels.items():  # every advertised channel: CDR with a ros2msg schema
        assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg"), topic
        schema = Schema(id=1, name=channel["schemaName"], encoding="ros2msg", data=channel["schema"].encode())
        assert DecoderFactory().decoder_for("cdr", schema) is not None, topic  # the full text parses
    assert {"/rosout", "/fleet/uav_states", "/fleet/episode_metrics"} <= set(got.channels)
    assert set(wanted) <= set(got.channels), sorted(got.channels)
    assert got.channels["/fleet/uav_states"]["schemaName"] == "qmacn_msgs/msg/UavState"
    assert got.channels["/fleet/uav_states"]["schema"] == channel_schema("qmacn_msgs/msg/UavState").text
    states = got.messages.get("/fleet/uav_states", [])
    assert len(states) >= 8, {t: len(m) for t, m in got.messages.items()}
    store = fleet_typestore()
    for _, payload in states:  # the app's decoder and rosbags' read the same forwarded bytes alike
        live = decode(got.channels["/fleet/uav_states"], payload)
        ref = store.deserialize_cdr(payload, "qmacn_msgs/msg/UavState")
        assert (live.uav_id, live.episode, live.step) == (ref.uav_id, ref.episode, ref.step)
        assert live.uav_id < 4 and live.header.frame_id == "map"
        assert 0.0 <= live.battery_fraction <= 1.0 and live.true_position.x == ref.true_position.x
    decoded = [store.deserialize_cdr(p, "qmacn_msgs/msg/UavState") for _, p in states]
    steps = {(m.episode, m.step) for m in decoded}
    assert len(steps) >= 2  # live: the fleet moved on while the client watched
    markers = got.messages.get("/fleet/markers", [])
    assert markers and all(decode(got.channels["/fleet/markers"], p).markers for _, p in markers)
