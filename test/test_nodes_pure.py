"""The fleet's pure logic: lockstep bookkeeping, parameter packets, episode metrics, agent action choice."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
import torch

from qmacn_ros.fleet import lockstep as ls
from qmacn_ros.fleet import packing
from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.policy import choose
from qmacn_ros.fleet.settings import AgentSettings, LearnerSettings, SimSettings
from qmacn_ros.interface import parameters as pp
from qmacn_ros.interface.malformed import MalformedError
from qmacn_ros.learning.classical import ClassicalActor
from qmacn_ros.learning.ctde import act
from qmacn_ros.schema import ConfigError, build

# --- lockstep ---------------------------------------------------------------------------------


def test_lockstep_closes_when_all_live_uavs_answered():
    lock = ls.Lockstep(n_uavs=3, n_actions=5, timeout_s=1.0)
    lock.open(0, 0, alive=[True, True, False], now=10.0)
    assert lock.offer(0, 0, 0, action=3, policy_version=2) is None
    assert not lock.complete
    assert lock.offer(1, 0, 0, action=1, policy_version=2) is None
    assert lock.complete  # the dead UAV 2 is not waited for
    closed = lock.close(now=10.25)
    assert closed.actions.tolist() == [3, 1, ls.HOVER]
    assert closed.timed_out == ()
    assert closed.policy_versions == (2, 2, -1)
    assert closed.latency_s == pytest.approx(0.25)
    assert lock.total_timeouts == 0
    assert not lock.is_open


def test_lockstep_timeout_plays_hover_and_counts():
    lock = ls.Lockstep(n_uavs=2, n_actions=5, timeout_s=0.5)
    lock.open(1, 7, alive=[True, True], now=0.0)
    lock.offer(1, 1, 7, action=4, policy_version=0)
    assert not lock.expired(0.49)
    assert lock.expired(0.5)
    closed = lock.close(now=0.5)
    assert closed.actions.tolist() == [ls.HOVER, 4]
    assert closed.timed_out == (0,)
    assert lock.total_timeouts == 1
    assert lock.timeouts_per_uav.tolist() == [1, 0]
    lock.open(1, 8, alive=[True, True], now=1.0)
    closed = lock.close(now=1.5)
    assert closed.timed_out == (0, 1)
    assert lock.total_timeouts == 3


@pytest.mark.parametrize(
    ("uav", "episode", "step", "action", "reason"),
    [
        (5, 2, 3, 0, ls.UNKNOWN_UAV),
        (0, 2, 3, 5, ls.ACTION_OUT_OF_RANGE),
        (0, 2, 2, 0, ls.STALE_STEP),
        (0, 1, 9, 0, ls.STALE_STEP),
        (0, 2, 4, 0, ls.FUTURE_STEP),
        (0, 3, 0, 0, ls.FUTURE_STEP),
        (2, 2, 3, 0, ls.DEAD_UAV),
    ],
)
def test_lockstep_rejects_bad_moves_and_keeps_waiting(uav, episode, step, action, reason):
    lock = ls.Lockstep(n_uavs=3, n_actions=5, timeout_s=1.0)
    lock.open(2, 3, alive=[True, True, False], now=0.0)
    assert lock.offer(uav, episode, step, action, 0) == reason
    assert lock.missing() == (0, 1)


def test_lockstep_duplicate_keeps_the_first_move_and_no_step_open():
    lock = ls.Lockstep(n_uavs=1, n_actions=5, timeout_s=1.0)
    assert lock.offer(0, 0, 0, 1, 0) == ls.NO_STEP_OPEN
    lock.open(0, 0, alive=[True], now=0.0)
    assert lock.offer(0, 0, 0, 1, 0) is None
    assert lock.offer(0, 0, 0, 2, 0) == ls.DUPLICATE
    assert lock.close(0.1).actions.tolist() == [1]


def test_lockstep_drops_a_move_of_parameters_older_than_min_version():
    lock = ls.Lockstep(n_uavs=2, n_actions=5, timeout_s=1.0)
    lock.min_version = 3
    lock.open(0, 0, alive=[True, True], now=0.0)
    assert lock.offer(0, 0, 0, 1, policy_version=2) == ls.OLD_PARAMETERS
    assert lock.offer(1, 0, 0, 2, policy_version=4) is None  # newer is taken (a learner's republish)
    assert lock.missing() == (0,)
    assert lock.offer(0, 0, 0, 1, policy_version=3) is None  # the same UAV, now on the version
    assert lock.close(0.1).actions.tolist() == [1, 2]


def test_drop_counter():
    drops = DropCounter()
    assert drops.add("a") == 1
    assert drops.add("a") == 2
    drops.add("b")
    assert drops["a"] == 2 and drops["c"] == 0 and drops.total == 3
    assert drops.as_dict() == {"a": 2, "b": 1}


# --- parameter packets --------------------------------------------------------------------------


@pytest.fixture
def actor() -> ClassicalActor:
    torch.manual_seed(0)
    return ClassicalActor(input_dim=7, n_actions=5, hidden=6)


def test_checksum_is_crc32_of_little_endian_float32():
    values = np.array([1.0, -2.5, 3.25], dtype=np.float32)
    expected = zlib.crc32(struct.pack("<3f", 1.0, -2.5, 3.25))
    assert pp.checksum(values) == expected
    assert pp.checksum(values.astype(">f4")) == expected  # byte order of the input does not matter


def test_pack_validate_apply_roundtrip(actor):
    packet = packing.pack(actor, uav_id=2, version=7)
    assert packet.layout.names == ("net.0.weight", "net.0.bias", "net.2.weight", "net.2.bias")
    assert packet.layout.shapes == ((6, 7), (6,), (5, 6), (5,))
    assert packet.layout.ranks == (2, 1, 2, 1)
    assert packet.layout.shape_dims == (6, 7, 6, 5, 6, 5)
    assert packet.values.size == packet.layout.size == actor.num_parameters() == 6 * 7 + 6 + 5 * 6 + 5
    rebuilt = pp.layout_from_fields(packet.layout.names, packet.layout.ranks, packet.layout.shape_dims)
    assert rebuilt == packet.layout
    torch.manual_seed(1)
    other = ClassicalActor(input_dim=7, n_actions=5, hidden=6)
    values = pp.validate(packet, 2, other.architecture(), packing.layout_of(other))
    packing.apply(other, values)
    assert torch.equal(other.get_flat_parameters(), actor.get_flat_parameters())


def _tamper(packet: pp.ParameterPacket, **changes) -> pp.ParameterPacket:
    fields = dict(packet.__dict__)
    fields.update(changes)
    return pp.ParameterPacket(**fields)


def test_validate_rejects_each_kind_of_bad_packet(actor):
    packet = packing.pack(actor, uav_id=0, version=1)
    arch, layout = actor.architecture(), packing.layout_of(actor)
    short = packet.values[:-1].copy()
    flipped = packet.values.copy()
    flipped[3] += 1.0
    nan = packet.values.copy()
    nan[0] = np.nan
    cases = {
        pp.WRONG_UAV: _tamper(packet, uav_id=1),
        pp.WRONG_ARCHITECTURE: _tamper(packet, architecture="quantum-actor:qubits=4"),
        pp.WRONG_SHAPE: _tamper(packet, layout=pp.Layout(layout.names, ((7, 6), (6,), (5, 6), (5,)))),
        pp.WRONG_LENGTH: _tamper(packet, values=short, checksum=pp.checksum(short)),
        pp.WRONG_CHECKSUM: _tamper(packet, values=flipped),
        pp.NOT_FINITE: _tamper(packet, values=nan, checksum=pp.checksum(nan)),
    }
    for reason, bad in cases.items():
        with pytest.raises(MalformedError) as info:
            pp.validate(bad, 0, arch, layout)
        assert info.value.reason == reason


def test_layout_from_inconsistent_fields():
    with pytest.raises(MalformedError, match="ranks"):
        pp.layout_from_fields(["a", "b"], [1], [3])
    with pytest.raises(MalformedError, match="shape_dims"):
        pp.layout_from_fields(["a"], [2], [3])


# --- action choice ----------------------------------------------------------------------------


@pytest.mark.parametrize("selection", ["argmax", "sample"])
@pytest.mark.parametrize("epsilon", [0.0, 0.5, 1.0])
def test_choose_agrees_with_the_offline_act(actor, selection, epsilon):
    obs = np.random.default_rng(3).normal(size=(20, 7)).astype(np.float32)
    rng_a, rng_b = np.random.default_rng(11), np.random.default_rng(11)
    explored = 0
    for x in obs:
        c = choose(actor, x, epsilon, rng_a, selection)
        expected = act([actor], x[None, None], epsilon, rng_b, selection)[0, 0]
        assert c.action == expected
        assert c.probabilities.sum() == pytest.approx(1.0)
        explored += c.explored
    if epsilon == 0.0:
        assert explored == 0
    if epsilon == 1.0:
        assert explored == len(obs)


# --- settings ---------------------------------------------------------------------------------


def test_settings_validation_names_the_parameter():
    with pytest.raises(ConfigError, match=r"agent\.uav_id: must be >= 0"):
        build(AgentSettings, {"uav_id": -1}, "agent")
    with pytest.raises(ConfigError, match=r"sim\.move_timeout_s: must be > 0"):
        build(SimSettings, {"move_timeout_s": 0.0}, "sim")
    with pytest.raises(ConfigError, match=r"learner\.publish_every_updates"):
        build(LearnerSettings, {"publish_every_updates": "3"}, "learner")
    assert build(SimSettings, {"move_timeout_s": 2}, "sim").move_timeout_s == 2.0
