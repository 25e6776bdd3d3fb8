"""Bounded cost per message (#26 item 3): the raw CDR size and shape check against real serialized
messages (rclpy.serialization), the per-sender token bucket, and Admission's counting."""

from __future__ import annotations

import array
import random
import struct

import pytest

pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from qmacn_msgs.msg import (
    ActorParameters,
    EpisodeMetrics,
    Experience,
    Move,
    Observation,
    UavState,
    UserStates,
)
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.bag.older import APPENDED
from qmacn_ros.fleet.admission import RATE_LIMITED, Admission, SenderRates, TokenBucket
from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.freshness import STAMP_BYTES
from qmacn_ros.fleet.signing import ED25519_SIGNATURE_BYTES, TRAILER_WORDS
from qmacn_ros.interface import cdr, topics
from qmacn_ros.interface.cdr import CDR_MALFORMED, SHAPE_LIMIT, SIZE_LIMIT, CdrError
from qmacn_ros.interface.message_limits import (
    MAX_SIGNATURE_BYTES,
    MAX_STATUS_TRAILER_WORDS,
    ParameterCounts,
    Sizes,
    topic_limit,
)
from qmacn_ros.interface.parameters import Layout
from qmacn_ros.nodes.admitted import sender_of
from qmacn_ros.nodes.markers import fleet_markers

M, OBS, N, ACTIONS = 4, 7, 5, 5
STATE = 2 * M * N
ACTOR = Layout(("w0", "w1", "b"), ((3, 4), (4, 5), (5,)))  # 12 + 20 + 5 = 37 values, 5 dims
SIZES = Sizes(M, OBS, STATE, ACTIONS, ACTOR, n_users=N)


def f32(n: int) -> array.array:
    return array.array("f", [0.5] * n)


def genuine() -> dict:
    """One genuine message of every admitted topic, at the sizes of SIZES, signed as long as the longest
    signature (stamp + Ed25519)."""
    sig = bytes(range(STAMP_BYTES + ED25519_SIGNATURE_BYTES))
    return {
        topics.MOVE: Move(episode=2, step=9, uav_id=1, action=3, policy_version=4,
                          action_probabilities=f32(ACTIONS), explored=True, signature=sig[:48]),
        topics.OBSERVATION: Observation(episode=2, step=9, uav_id=1, values=f32(OBS), alive=True,
                                        env_digest="0123456789abcdef", signature=sig[:48]),
        topics.EXPERIENCE: Experience(episode=2, step=9, num_uavs=M, obs_dim=OBS, state=f32(STATE),
                                      observations=f32(M * OBS), actions=bytes(M), reward=1.5,
                                      next_state=f32(STATE), next_observations=f32(M * OBS),
                                      env_digest="0123456789abcdef", signature=sig[:48]),
        topics.ACTOR_PARAMETERS: ActorParameters(
            version=3, uav_id=1, architecture="quantum-actor:qubits=4,layers=3,in=7,out=5",
            values=f32(ACTOR.size), names=list(ACTOR.names), ranks=bytes(ACTOR.ranks),
            shape_dims=array.array("I", ACTOR.shape_dims), checksum=7, env_digest="0123456789abcdef",
            signature=sig),
        topics.AGENT_STATUS: UInt64MultiArray(data=[1, 2] + [3] * TRAILER_WORDS),
        topics.LEARNER_STATUS: UInt64MultiArray(data=[1, 2, 3] + [3] * TRAILER_WORDS),
        topics.RECORDER_STATUS: UInt64MultiArray(data=[1, 1, 1, 0, 5] + [3] * TRAILER_WORDS),
        # what only the recorder checks
        topics.UAV_STATES: UavState(episode=2, step=9, uav_id=3, altitude_m=100.0, alive=True),
        topics.USERS: UserStates(episode=2, step=9, positions=[Point(x=1.0)] * N, traffic_class=bytes(N),
                                 requested_rate_mbps=[1.0] * N, serving_uav=[-1] * N,
                                 achieved_rate_mbps=[1.0] * N, shannon_rate_mbps=[1.0] * N,
                                 sinr_db=[-1000.0] * N, qos=[0.5] * N),
        topics.EPISODE_METRICS: EpisodeMetrics(episode=2, mode="inference", steps=45,
                                               energy_consumed_j=[1.0] * M, final_residual_j=[2.0] * M,
                                               signature=sig[:48]),
        topics.MARKERS: fleet_markers(Time(sec=1), np.ones((M, 2)), np.full(M, 100.0), np.ones(M, bool),
                                      np.ones((N, 2)), np.arange(N) % M - 1, 250.0),
    }


def reason(row: topics.Topic, data: bytes) -> str | None:
    limit = topic_limit(row, SIZES)
    try:
        cdr.check(data, limit.layout, limit.limits, limit.max_bytes)
    except CdrError as exc:
        return exc.reason
    return None


def test_the_interface_bounds_are_the_signing_sizes():
    assert MAX_SIGNATURE_BYTES == STAMP_BYTES + ED25519_SIGNATURE_BYTES
    assert MAX_STATUS_TRAILER_WORDS == TRAILER_WORDS


@pytest.mark.parametrize("row", list(genuine()), ids=lambda r: r.relative)
def test_genuine_messages_pass_and_fit_their_byte_limit(row):
    data = serialize_message(genuine()[row])
    assert reason(row, data) is None
    assert len(data) <= topic_limit(row, SIZES).max_bytes


def test_byte_limits_bound_the_largest_genuine_message_tightly():
    """A Move at every limit (frame id of 256 characters, 5 probabilities, an 80-byte signature)
    serializes to 412 bytes by hand; the bound may exceed it only by the alignment slack it assumes (at
    most 7 bytes per field and after the end)."""
    msg = Move(action_probabilities=f32(ACTIONS), signature=bytes(MAX_SIGNATURE_BYTES))
    msg.header.frame_id = "f" * 256
    data = serialize_message(msg)
    # encapsulation 4, stamp 8, frame id (4 + 257 + 3 padding), episode and step 8, uav_id and action 2,
    # padding to 8 (payload offset 282 -> 288) 6, policy_version 8, probabilities 4 + 20, explored 1,
    # padding 3, signature 4 + 80
    assert len(data) == 4 + 8 + 264 + 8 + 2 + 6 + 8 + 4 + 20 + 1 + 3 + 4 + 80 == 412
    assert reason(topics.MOVE, data) is None
    bound = topic_limit(topics.MOVE, SIZES).max_bytes
    assert len(data) <= bound <= len(data) + 7 * (len(cdr.HEADER.fields) + 8 + 1)
    msg.header.frame_id = "f" * 257
    assert reason(topics.MOVE, serialize_message(msg)) == SHAPE_LIMIT


def test_oversized_messages_are_rejected_by_their_length():
    status = serialize_message(UInt64MultiArray(data=list(range(200_000))))  # 1.6 MB, as the issue's
    assert len(status) > 1_600_000
    assert reason(topics.AGENT_STATUS, status) == SIZE_LIMIT
    packet = serialize_message(ActorParameters(names=[f"n{i}" for i in range(100_000)]))
    assert reason(topics.ACTOR_PARAMETERS, packet) == SIZE_LIMIT


@pytest.mark.parametrize("row, field, n", [
    (topics.MOVE, "action_probabilities", ACTIONS + 1),
    (topics.OBSERVATION, "values", OBS + 1),
    (topics.EXPERIENCE, "actions", M + 1),
    (topics.ACTOR_PARAMETERS, "names", len(ACTOR.names) + 1),
    (topics.USERS, "qos", N + 1),
    (topics.EPISODE_METRICS, "final_residual_j", M + 1),
])
def test_a_sequence_longer_than_the_profile_allows_is_a_shape_rejection(row, field, n):
    msg = genuine()[row]
    value = getattr(msg, field)
    setattr(msg, field, [*value, value[0]] if isinstance(value, list) else value[:0] + value[:1] * n)
    data = serialize_message(msg)
    assert len(data) <= topic_limit(row, SIZES).max_bytes  # within the byte limit: the shape decides
    assert reason(row, data) == SHAPE_LIMIT


def test_status_arrays_take_only_their_words_and_an_empty_layout():
    assert reason(topics.AGENT_STATUS, serialize_message(UInt64MultiArray(data=[1] * 12))) == SHAPE_LIMIT
    assert reason(topics.RECORDER_STATUS, serialize_message(UInt64MultiArray(data=[1] * 14))) is None
    msg = UInt64MultiArray(data=[1, 2])
    msg.layout.dim = [_dimension()]
    assert reason(topics.AGENT_STATUS, serialize_message(msg)) == SHAPE_LIMIT


def _dimension():
    from std_msgs.msg import MultiArrayDimension

    return MultiArrayDimension(label="x", size=2, stride=2)


@pytest.mark.parametrize("row", list(genuine()), ids=lambda r: r.relative)
def test_every_truncation_is_malformed(row):
    """... but where a message ends before a field appended since bags were first recorded (bag/older.py:
    the signature of EpisodeMetrics, #26), which qmacn-play republishes from such bags."""
    msg = genuine()[row]
    data = serialize_message(msg)
    older_end = None
    if row == topics.EPISODE_METRICS:
        msg.signature = b""
        older_end = len(serialize_message(msg)) - len(APPENDED[row.msgtype])  # the bytes of the older type
    for cut in range(len(data) - cdr.TRAILING_SLACK - 1):
        older = older_end is not None and older_end <= cut < older_end + 4
        assert reason(row, data[:cut]) == (None if older else CDR_MALFORMED), cut


def test_malformed_bytes():
    data = serialize_message(genuine()[topics.MOVE])
    assert reason(topics.MOVE, b"\x01\x00" + data[2:]) == CDR_MALFORMED  # no encapsulation header
    assert reason(topics.MOVE, data + bytes(8)) == CDR_MALFORMED  # bytes after the last field
    no_nul = bytearray(data)
    no_nul[16] = ord("x")  # the frame id's NUL (its length 1 at offset 12)
    assert struct.unpack_from("<I", data, 12)[0] == 1
    assert reason(topics.MOVE, bytes(no_nul)) == CDR_MALFORMED
    zero = bytearray(data)
    struct.pack_into("<I", zero, 12, 0)  # a string length 0 (no NUL)
    assert reason(topics.MOVE, bytes(zero)) == CDR_MALFORMED
    huge = bytearray(data)
    struct.pack_into("<I", huge, 12, 2**32 - 1)
    assert reason(topics.MOVE, bytes(huge)) == SHAPE_LIMIT


def test_random_bytes_only_ever_fail_as_cdr_errors():
    rng = random.Random(4)
    base = serialize_message(genuine()[topics.ACTOR_PARAMETERS])
    for _ in range(2000):
        data = bytearray(base)
        for _ in range(rng.randint(1, 6)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        data = bytes(data[:rng.randint(0, len(data))]) if rng.random() < 0.3 else bytes(data)
        if reason(topics.ACTOR_PARAMETERS, data) is None:  # what passes converts
            deserialize_message(data, ActorParameters)


def test_header_episode_step_reads_a_move():
    data = serialize_message(genuine()[topics.MOVE])
    assert cdr.header_episode_step(data) == (2, 9)
    with pytest.raises(ValueError):
        cdr.header_episode_step(data[:20])


def test_parameter_limits_need_the_actor():
    with pytest.raises(ValueError):
        topic_limit(topics.ACTOR_PARAMETERS, Sizes(M, OBS, STATE, ACTIONS))
    with pytest.raises(ValueError, match="number of users"):
        topic_limit(topics.USERS, Sizes(M, OBS, STATE, ACTIONS, ACTOR))
    for row in (topics.DIAGNOSTICS, topics.TF, topics.ODOMETRY):  # recorded unchecked
        with pytest.raises(ValueError, match="nothing in the fleet reads it"):
            topic_limit(row, SIZES)


def test_markers_hold_two_per_uav_and_one_of_the_users():
    markers = genuine()[topics.MARKERS]
    assert len(markers.markers) == 2 * M + 1 and len(markers.markers[-1].points) == N
    markers.markers.append(markers.markers[0])
    assert reason(topics.MARKERS, serialize_message(markers)) == SHAPE_LIMIT
    markers = genuine()[topics.MARKERS]
    markers.markers[-1].points.append(Point())
    assert reason(topics.MARKERS, serialize_message(markers)) == SHAPE_LIMIT
    markers = genuine()[topics.MARKERS]
    markers.markers[0].text = "t" * 257
    assert reason(topics.MARKERS, serialize_message(markers)) == SHAPE_LIMIT


def test_the_widest_parameter_counts_admit_every_actor_they_were_taken_of():
    small = Layout(("w",), ((50,),))
    counts = ParameterCounts.widest([ACTOR, small])
    assert counts == ParameterCounts(50, 3, 5)
    wide = Sizes(M, OBS, STATE, ACTIONS, counts)
    packet = genuine()[topics.ACTOR_PARAMETERS]
    limit = topic_limit(topics.ACTOR_PARAMETERS, wide)
    cdr.check(serialize_message(packet), limit.layout, limit.limits, limit.max_bytes)
    packet.values = f32(50)
    cdr.check(serialize_message(packet), limit.layout, limit.limits, limit.max_bytes)
    packet.values = f32(51)
    with pytest.raises(CdrError):
        cdr.check(serialize_message(packet), limit.layout, limit.limits, limit.max_bytes)


# ------------------------------------------------------------------------------------------ rates
def test_token_bucket_spends_its_burst_then_refills_at_its_rate():
    bucket = TokenBucket(rate=10.0, burst=3, now=0.0)
    assert [bucket.take(0.0) for _ in range(4)] == [True, True, True, False]
    assert not bucket.take(0.05)  # half a token
    assert bucket.take(0.1)  # one token after 0.1 s at 10/s
    assert not bucket.take(0.1)
    assert [bucket.take(10.0) for _ in range(4)] == [True, True, True, False]  # refilled only to the burst


def test_sender_rates_are_per_sender_and_topic_and_bounded():
    rates = SenderRates(rate=1.0, burst=2, max_senders=3)
    assert [rates.admits("/a", b"x", 0.0) for _ in range(3)] == [True, True, False]
    assert rates.admits("/a", b"y", 0.0) and rates.admits("/b", b"x", 0.0)  # others keep their own
    for i in range(10):
        rates.admits("/a", bytes([i]), 0.0)
    assert len(rates) == 3


def test_admission_counts_each_reason_and_leaves_unknown_senders_unlimited():
    drops = DropCounter()
    now = [0.0]
    gate = Admission(SenderRates(rate=100.0, burst=2), drops, clock=lambda: now[0])
    limit = topic_limit(topics.MOVE, SIZES)
    good = serialize_message(genuine()[topics.MOVE])
    assert [gate.admits("/m", good, limit, b"gid") for _ in range(3)] == [True, True, False]
    assert all(gate.admits("/m", good, limit, None) for _ in range(10))  # no GID: limits only
    assert not gate.admits("/m", bytes(5000), limit, None)
    assert not gate.admits("/m", good[:30], limit, None)
    now[0] = 1.0
    assert gate.admits("/m", good, limit, b"gid")
    expected = {RATE_LIMITED: 1, SIZE_LIMIT: 1, CDR_MALFORMED: 1}
    assert gate.counts() == expected and drops.as_dict() == expected


def test_sender_of_message_info():
    assert sender_of({"source_timestamp": 1}) is None  # the Jazzy rclpy's message info
    assert sender_of(None) is None
    assert sender_of({"publisher_gid": b"\x01\x02"}) == b"\x01\x02"
    assert sender_of({"publisher_gid": [1, 2]}) == bytes([1, 2])
    assert sender_of({"publisher_gid": {"data": [1, 2]}}) == bytes([1, 2])
