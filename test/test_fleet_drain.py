"""A keyless flood of junk moves (#26 item 3): each callback drains its subscription
(``nodes/admitted.py`` :func:`drain`), and the sim drops a move the lockstep would drop by its key, before
it checks, converts or authenticates it (``Lockstep.check``, ``cdr.after_header``, ``Admission.admits``'
``screen``). The node tests run under both executors the fleet uses."""

from __future__ import annotations

import array
import contextlib
import os
import random
import struct
from types import SimpleNamespace

import pytest
from conftest import RosHarness, unique_domain_id
from fleet_helpers import N_UAVS, fleet_keys, make_sim
from qmacn_msgs.msg import Move
from rclpy.exceptions import InvalidHandle
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from qmacn_ros.fleet import auth, guard, lockstep
from qmacn_ros.fleet.admission import Admission
from qmacn_ros.fleet.freshness import STAMP_BYTES
from qmacn_ros.fleet.lockstep import Lockstep
from qmacn_ros.fleet.signing import HMAC_BYTES
from qmacn_ros.interface import cdr, topics
from qmacn_ros.interface.cdr import CDR_MALFORMED, SIZE_LIMIT, CdrError
from qmacn_ros.interface.message_limits import MOVE_KEY, Sizes, topic_limit
from qmacn_ros.nodes import admitted
from qmacn_ros.nodes.sim_node import SimNode

ACTIONS = 5
LIMIT = topic_limit(topics.MOVE, Sizes(4, 7, 40, ACTIONS))


def raw_move(frame_id: str = "", **fields) -> bytes:
    values = dict(episode=2, step=9, uav_id=1, action=3, policy_version=4, explored=True,
                  action_probabilities=array.array("f", [0.2] * ACTIONS), signature=bytes(48))
    values.update(fields)
    msg = Move(**values)
    msg.header.frame_id = frame_id
    return serialize_message(msg)


# ---------------------------------------------------------------------------- the drain, on a fake handle

class FakeHandle:
    """What :func:`admitted.drain` uses of an rclpy subscription's handle: a lock and ``take_message``."""

    def __init__(self, messages: list[bytes], destroyed_after: int | None = None) -> None:
        self.messages, self.destroyed_after, self.takes, self.held = list(messages), destroyed_after, 0, False

    def __enter__(self) -> FakeHandle:
        if self.destroyed_after is not None and self.takes >= self.destroyed_after:
            raise InvalidHandle("destroyed")
        self.held = True
        return self

    def __exit__(self, *exc) -> None:
        self.held = False

    def take_message(self, msg_type, raw):
        assert self.held and msg_type is Move and raw is True  # taken under the lock, raw
        self.takes += 1
        return (self.messages.pop(0), {"source_timestamp": self.takes}) if self.messages else None


def fake_sub(handle: FakeHandle) -> SimpleNamespace:
    return SimpleNamespace(handle=handle, msg_type=Move, raw=True)


def test_drain_takes_everything_the_subscription_holds_in_order():
    handle, got = FakeHandle([b"a", b"b", b"c"]), []
    assert admitted.drain(fake_sub(handle), lambda data, info: got.append((data, info["source_timestamp"])),
                          limit=10) == 3
    assert got == [(b"a", 1), (b"b", 2), (b"c", 3)]
    assert handle.takes == 4  # the last take found it empty
    assert admitted.drain(fake_sub(handle), lambda *_: pytest.fail("nothing left"), limit=10) == 0


def test_drain_is_bounded_so_the_other_subscriptions_get_their_turn():
    handle, got = FakeHandle([bytes([i]) for i in range(10)]), []
    assert admitted.drain(fake_sub(handle), lambda data, _: got.append(data), limit=4) == 4
    assert got == [bytes([i]) for i in range(4)] and len(handle.messages) == 6 and handle.takes == 4
    assert admitted.DRAIN_MAX >= 100  # a pass of rclpy's executor (~0.2 ms) is worth many cheap rejections


def test_drain_stops_at_a_destroyed_subscription():
    handle, got = FakeHandle([b"a", b"b", b"c"], destroyed_after=2), []
    assert admitted.drain(fake_sub(handle), lambda data, _: got.append(data), limit=10) == 2
    assert got == [b"a", b"b"]


def test_take_appends_what_the_subscription_holds_in_order_under_one_hold():
    handle = FakeHandle([bytes([i]) for i in range(10)])
    assert admitted.take(fake_sub(handle), 4, [b"first"]) == [b"first", *[bytes([i]) for i in range(4)]]
    assert len(handle.messages) == 6 and not handle.held  # bounded; the handle released
    assert admitted.take(fake_sub(handle), 10, []) == [bytes([i]) for i in range(4, 10)]
    assert admitted.take(fake_sub(handle), 10, [b"x"]) == [b"x"]  # empty


def test_take_keeps_what_it_has_at_a_destroyed_subscription():
    handle = FakeHandle([b"a"], destroyed_after=0)
    assert admitted.take(fake_sub(handle), 10, [b"given"]) == [b"given"]


# ---------------------------------------------------------------------------- the cheap rejection order

def test_after_header_reads_a_moves_key_at_every_alignment():
    for n in range(17):  # the frame id's length moves the fields through every position modulo 8
        data = raw_move("f" * n, episode=70000, step=12, uav_id=3, action=4, policy_version=2**40 + 5)
        assert cdr.after_header(data, MOVE_KEY) == (70000, 12, 3, 4, 2**40 + 5), n
    assert cdr.header_episode_step(raw_move("abc")) == (2, 9)


def test_after_header_raises_only_value_errors_on_truncated_or_random_bytes():
    data = raw_move("xyz")
    # encapsulation 4, stamp 8, frame id length 4 and "xyz\0" 4, episode and step 8, UAV and action 2,
    # padding to the version's 8-byte alignment (from the byte after the encapsulation) 6, version 8
    end = 4 + 8 + 8 + 8 + 2 + 6 + 8
    for cut in range(len(data)):
        if cut < end:
            with pytest.raises(CdrError):
                cdr.after_header(data[:cut], MOVE_KEY)
        else:
            assert cdr.after_header(data[:cut], MOVE_KEY) == (2, 9, 1, 3, 4)
    huge = bytearray(data)
    struct.pack_into("<I", huge, 12, 2**32 - 1)  # a frame id longer than the message
    with pytest.raises(CdrError):
        cdr.after_header(bytes(huge), MOVE_KEY)
    rng = random.Random(5)
    for _ in range(2000):
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(60)))
        with contextlib.suppress(ValueError):  # and never another exception
            cdr.after_header(b"\x00\x01\x00\x00" + junk, MOVE_KEY)


def open_lockstep() -> Lockstep:
    ls = Lockstep(3, ACTIONS, 1.0)
    ls.open(2, 9, [True, True, False], now=0.0)
    ls.min_version = 4
    return ls


@pytest.mark.parametrize("move,reason", [
    ((7, 2, 9, 1, 4), lockstep.UNKNOWN_UAV),
    ((0, 2, 9, 5, 4), lockstep.ACTION_OUT_OF_RANGE),
    ((0, 2, 8, 1, 4), lockstep.STALE_STEP),
    ((0, 1, 99, 1, 4), lockstep.STALE_STEP),
    ((0, 2, 10, 1, 4), lockstep.FUTURE_STEP),
    ((2, 2, 9, 1, 4), lockstep.DEAD_UAV),
    ((0, 2, 9, 1, 3), lockstep.OLD_PARAMETERS),
    ((0, 2, 9, 1, 4), None),
])
def test_lockstep_check_is_offers_reason_and_changes_nothing(move, reason):
    ls = open_lockstep()
    assert ls.check(*move) == reason
    assert ls.missing() == (0, 1)  # nothing taken by the check
    assert ls.offer(*move) == reason
    assert ls.missing() == ((1,) if reason is None else (0, 1))
    if reason is None:  # taken: a second one is a duplicate, for check and offer alike
        assert ls.check(*move) == ls.offer(*move) == lockstep.DUPLICATE
    closed = Lockstep(3, ACTIONS, 1.0)
    assert closed.check(*move) == (lockstep.NO_STEP_OPEN if reason not in (lockstep.UNKNOWN_UAV,
                                                                            lockstep.ACTION_OUT_OF_RANGE)
                                   else reason)


def test_the_sims_screen_reads_the_raw_move_as_the_lockstep_would():
    ls = open_lockstep()
    sim = SimpleNamespace(loop=SimpleNamespace(lockstep=ls))
    refused = lambda **fields: SimNode._refused_move(sim, raw_move("frame", **fields))  # noqa: E731
    assert refused(uav_id=0, episode=2, step=9, action=1, policy_version=4) is None
    assert refused(uav_id=0, episode=2, step=8) == lockstep.STALE_STEP
    assert refused(uav_id=0, episode=2, step=10) == lockstep.FUTURE_STEP
    assert refused(uav_id=2, episode=2, step=9) == lockstep.DEAD_UAV
    assert refused(uav_id=0, episode=2, step=9, policy_version=3) == lockstep.OLD_PARAMETERS
    ls.offer(0, 2, 9, 1, 4)
    assert refused(uav_id=0, episode=2, step=9, action=1, policy_version=4) == lockstep.DUPLICATE
    assert SimNode._refused_move(sim, b"\x00\x01\x00\x00") is None  # unreadable: the check says why


def test_admission_screens_after_the_length_and_before_the_layout():
    seen: list[bytes] = []

    def screen(data):
        seen.append(data)
        return "duplicate_move" if data == duplicate else None

    gate, duplicate = Admission(None), raw_move(step=1)
    assert gate.admits("move", raw_move(), LIMIT, screen=screen)
    assert not gate.admits("move", duplicate, LIMIT, screen=screen)
    assert not gate.admits("move", raw_move() + bytes(LIMIT.max_bytes), LIMIT, screen=screen)  # by length
    assert not gate.admits("move", raw_move()[:-3], LIMIT, screen=screen)  # passes the screen, not the layout
    assert len(seen) == 3  # the oversized message never reached the screen
    assert gate.counts() == {"duplicate_move": 1, SIZE_LIMIT: 1, CDR_MALFORMED: 1}
    assert gate.drops.as_dict() == gate.counts()


# ---------------------------------------------------------------------------- the sim under a burst of junk

@pytest.fixture(params=["single_threaded", "events"])
def harness(request):
    """A fresh Context with the SingleThreadedExecutor or the EventsExecutor (the fleet's default)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    domain_id = unique_domain_id()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    make = EventsExecutor if request.param == "events" else SingleThreadedExecutor
    executor = make(context=context)
    ros = RosHarness(context=context, executor=executor, domain_id=domain_id)
    ros.executor_kind = request.param
    try:
        yield ros
    finally:
        for node in reversed(ros.nodes):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def test_junk_behind_and_before_a_genuine_move_costs_an_hmac_only_while_it_could_be_taken(harness, profile):
    """Junk for the open step before UAV 0's genuine move is authenticated (and rejected); junk after it,
    or for a step that is not open, is dropped by its key; more junk than a default reader holds
    (``READER_DEPTH``) does not push the genuine move out of the sim's move history."""
    ros = harness
    sim = make_sim(ros, profile, startup_timeout_s=0.0, move_timeout_s=60.0, training_episodes=1,
                   executor=ros.executor_kind)
    tap = ros.make_node("tap")
    deep = QoSProfile(depth=4000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)  # the tap's own writer loses nothing
    pub = tap.create_publisher(Move, topics.MOVE.name(0), deep)
    assert ros.spin_until(lambda: sim.loop.lockstep.key == (0, 0), timeout_s=10.0)
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0)
    stamp = auth.sim_auth(True, str(fleet_keys()), 8).stamp()  # this run's, as the attacker copies it

    def junk(step: int) -> Move:
        return Move(episode=0, step=step, uav_id=0, signature=stamp + os.urandom(HMAC_BYTES))

    signer = auth.agent_auth(True, str(fleet_keys()), 0)
    before, after, closed = 40, topics.READER_DEPTH + 300, 25
    assert topics.MOVE.reader_depth >= before + 1 + after + closed
    for _ in range(before):
        pub.publish(junk(0))
    pub.publish(signer.sign_move(Move(episode=0, step=0, uav_id=0, action=1)))
    for _ in range(after):
        pub.publish(junk(0))
    for _ in range(closed):
        pub.publish(junk(5))
    total = before + 1 + after + closed
    assert ros.spin_until(lambda: sum(sim.drops.as_dict().values()) >= total - 1, timeout_s=20.0), (
        sim.drops.as_dict())
    assert sim.loop.lockstep.missing() == tuple(range(1, N_UAVS))  # UAV 0's genuine move was taken
    assert sim.auth.counts() == {guard.Reason.BAD_SIGNATURE: before}
    assert sim.admission.counts() == {lockstep.DUPLICATE: after, lockstep.FUTURE_STEP: closed}
    assert sim.drops.as_dict() == {guard.Reason.BAD_SIGNATURE: before, lockstep.DUPLICATE: after,
                                   lockstep.FUTURE_STEP: closed}
    assert len(stamp) == STAMP_BYTES
