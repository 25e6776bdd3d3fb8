"""The recorder's progress (qmacn_ros.bag.progress): a state counts once its UserStates and every
UavState are written, whatever order the two topics' messages are taken in."""

from __future__ import annotations

from qmacn_ros.bag.progress import StateProgress


def test_a_state_is_written_once_its_users_and_every_uav_state_are():
    p = StateProgress(3)
    assert p.written() is None
    for step in range(5):  # UserStates taken far ahead of UavState (one reader each)
        p.users(0, step)
    assert p.written() is None  # no UavState yet
    p.uav_state(0, 0)
    p.uav_state(0, 0)
    assert p.written() is None  # 2 of 3 UAVs of state 0
    p.uav_state(0, 0)
    assert p.written() == (0, 0)
    p.uav_state(0, 1)
    assert p.written() == (0, 0)
    for _ in range(2):
        p.uav_state(0, 1)
    assert p.written() == (0, 1)  # the UavState of state 1 complete, users at 4
    for _ in range(3):
        p.uav_state(0, 2)
    p.uav_state(1, 0)  # a later state: the one before is complete anyway (one writer, in order)
    assert p.written() == (0, 2)
    for _ in range(3):
        p.uav_state(0, 3)
        p.uav_state(0, 4)
        p.uav_state(1, 0)
    assert p.written() == (0, 4)  # now the users' reader is the one behind
    p.users(1, 0)
    assert p.written() == (1, 0)


def test_a_restarted_recorder_mid_state_and_one_without_uav_states():
    p = StateProgress(4)
    p.uav_state(2, 7)  # the last of state (2, 7): the earlier ones went to the recorder before it
    p.users(2, 7)
    assert p.written() is None
    p.uav_state(2, 8)
    assert p.written() == (2, 7)
    q = StateProgress(4, with_uav_states=False)
    q.users(0, 3)
    assert q.written() == (0, 3)
