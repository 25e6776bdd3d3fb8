"""Every qmacn_msgs message survives a DDS round trip in-process with all fields intact."""

from __future__ import annotations

import importlib
import math

import pytest

pytest.importorskip("rclpy", reason="needs ROS: run scripts/test.sh")
qmacn_msgs = pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")

from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy  # noqa: E402


def get_message(name: str):
    """The message class of ``pkg/msg/Type`` (rosidl_runtime_py is not on PyPI)."""
    pkg, _, cls = name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)

MESSAGE_NAMES = [
    "UavState",
    "UserStates",
    "Observation",
    "Move",
    "Experience",
    "ActorParameters",
    "EpisodeMetrics",
]

_INT_LIMITS = {
    "int8": (-128, 127), "uint8": (0, 255), "int16": (-32768, 32767), "uint16": (0, 65535),
    "int32": (-(2**31), 2**31 - 1), "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1), "uint64": (0, 2**64 - 1), "octet": (0, 255), "byte": (0, 255),
}


def _scalar(type_name: str, seed: int):
    """A non-default value of a primitive ROS type (near the type's upper limit to catch truncation)."""
    if type_name == "boolean":
        return True
    if type_name in ("float", "double"):
        return 1.5 + seed  # exactly representable in float32
    if type_name in _INT_LIMITS:
        lo, hi = _INT_LIMITS[type_name]
        return hi - seed if seed % 2 == 0 or lo == 0 else lo + seed
    if type_name in ("string", "wstring"):
        return f"value-{seed}-ü"
    raise AssertionError(f"no filler for {type_name}")


def _fill(msg, seed: int = 1):
    """Set every field of ``msg`` (recursively) to a distinct non-default value."""
    for i, (name, type_str) in enumerate(msg.get_fields_and_field_types().items()):
        s = seed + i
        base = type_str.split("<")[0]
        is_seq = base.startswith("sequence") or "[" in type_str
        elem = type_str
        if base.startswith("sequence"):
            elem = type_str[len("sequence<"):-1].split(",")[0]
        elif "[" in type_str:
            elem = type_str.split("[")[0]
        if "/" in elem:
            pkg, _, cls = elem.partition("/")
            cls_type = get_message(f"{pkg}/msg/{cls}")
            value = [_fill(cls_type(), s + k) for k in range(3)] if is_seq else _fill(cls_type(), s)
        elif is_seq:
            value = [_scalar(elem, s + k) for k in range(4)]
        else:
            value = _scalar(elem, s)
        setattr(msg, name, value)
    return msg


def _as_plain(msg):
    """Nested plain-Python form of a message for comparison."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: _as_plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == "array" or hasattr(msg, "tolist"):
        return [_as_plain(v) for v in (msg.tolist() if hasattr(msg, "tolist") else msg)]
    return msg


@pytest.mark.parametrize("name", MESSAGE_NAMES)
def test_message_round_trips_through_dds(ros, name):
    msg_type = getattr(qmacn_msgs, name)
    sent = _fill(msg_type())
    qos = QoSProfile(depth=5, reliability=QoSReliabilityPolicy.RELIABLE,
                     durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    pub_node = ros.make_node(f"pub_{name.lower()}")
    sub_node = ros.make_node(f"sub_{name.lower()}")
    received = []
    pub = pub_node.create_publisher(msg_type, f"roundtrip/{name}", qos)
    sub_node.create_subscription(msg_type, f"roundtrip/{name}", received.append, qos)
    pub.publish(sent)
    assert ros.spin_until(lambda: received, timeout_s=10.0), f"{name} never arrived"
    got = received[0]
    assert got == sent
    assert _as_plain(got) == _as_plain(sent)


def test_filler_sets_non_defaults():
    """Guard for the round-trip test itself: the filler changes every top-level field."""
    for name in MESSAGE_NAMES:
        msg_type = getattr(qmacn_msgs, name)
        default, filled = _as_plain(msg_type()), _as_plain(_fill(msg_type()))
        for key in default:
            assert default[key] != filled[key], f"{name}.{key} not exercised"


def test_message_constants_match_the_environment_contract():
    assert (qmacn_msgs.Move.HOVER, qmacn_msgs.Move.EAST, qmacn_msgs.Move.WEST,
            qmacn_msgs.Move.NORTH, qmacn_msgs.Move.SOUTH) == (0, 1, 2, 3, 4)
    assert qmacn_msgs.UserStates.NO_UAV == -1
    assert not math.isnan(qmacn_msgs.EpisodeMetrics().total_reward)


def test_users_msg_carries_the_step_reward_and_overlap():
    """The sim's UserStates builder: r and tau of the step in float64 (qmacn-analyze sums them)."""
    import numpy as np
    from builtin_interfaces.msg import Time

    from qmacn_ros.nodes.convert import SINR_NOT_SERVED_DB, users_msg

    reward = 0.1 + 0.2  # not representable in float32: must survive unrounded
    msg = users_msg(Time(), 3, 2, np.float64(reward), np.float64(0.5), np.array([[1.0, 2.0], [3.0, 4.0]]),
                    np.array([0, 2]), np.array([10.0, 20.0]), np.array([1, -1]), np.array([385.0, 0.0]),
                    np.array([400.0, 0.0]), np.array([12.5, -np.inf]), np.array([0.9, 0.0]))
    assert (msg.episode, msg.step, msg.reward, msg.overlap) == (3, 2, reward, 0.5)
    assert type(msg.reward) is float and type(msg.overlap) is float
    assert list(msg.serving_uav) == [1, -1] and list(msg.sinr_db) == [12.5, SINR_NOT_SERVED_DB]
