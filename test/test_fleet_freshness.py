"""Freshness without ROS (qmacn_ros/fleet/freshness.py, drops.StepOrder, the guards' run binding, the
key folder's run id, the learner's persisted order): replays of this run's and of an earlier run's
genuine messages are rejected and counted; restarted senders are taken."""

from __future__ import annotations

import copy
import shutil
import struct
import time
from types import SimpleNamespace

import numpy as np
import pytest

from qmacn_ros.fleet import auth, freshness, key_files
from qmacn_ros.fleet.drops import DropCounter, StepOrder
from qmacn_ros.interface.status import AgentStatus, LearnerStatus, RecorderStatus, new_boot_id
from qmacn_ros.schema import ConfigError
from qmacn_ros.tools import keys as keys_cli

N_UAVS = 2


@pytest.fixture()
def runs(tmp_path):
    """The same keys in two runs: ``a`` (an earlier run) and ``b`` (this run), as ``--keys`` reused."""
    a = tmp_path / "a"
    key_files.make_keys(a, N_UAVS)
    b = tmp_path / "b"
    shutil.copytree(a, b)
    key_files.new_run(b)
    return a, b


def _move(episode=1, step=4):
    return SimpleNamespace(episode=episode, step=step, uav_id=1, action=2, policy_version=3,
                           action_probabilities=np.full(5, 0.2, np.float32), explored=True, signature=b"")


def _observation(episode=1, step=4):
    return SimpleNamespace(episode=episode, step=step, uav_id=1, values=np.arange(5, dtype=np.float32),
                           alive=True, explore=False, epsilon=0.0, env_digest="ab", signature=b"")


def _experience(episode=1, step=4):
    return SimpleNamespace(episode=episode, step=step, num_uavs=N_UAVS, obs_dim=5,
                           state=np.ones(4, np.float32),
                           observations=np.ones(10, np.float32), actions=bytes([1, 2]), reward=0.5,
                           next_state=np.ones(4, np.float32), next_observations=np.ones(10, np.float32),
                           truncated=False, terminated=False, env_digest="ab", signature=b"")


def _params(version=2):
    return SimpleNamespace(version=version, uav_id=1, architecture="a", values=np.ones(3, np.float32),
                           names=["w"], ranks=bytes([1]), shape_dims=[3], checksum=1, env_digest="ab",
                           signature=b"")


# ---------------------------------------------------------------------------- stamps and boot ids


def test_stamp_round_trip_and_short_fields():
    sig = freshness.stamp(2**64 - 1, 12345) + b"tag"
    assert sig[:16] == struct.pack("<QQ", 2**64 - 1, 12345)
    assert freshness.split(sig) == (2**64 - 1, 12345, b"tag")
    assert freshness.split(b"") is None and freshness.split(bytes(15)) is None  # an old bag's or none


def test_boot_ids_grow_with_the_start_time():
    first = new_boot_id()
    time.sleep(0.002)
    second = new_boot_id()
    assert 0 < first < second < 2**63
    # the high bits are the start time in microseconds (11 random bits below them)
    assert abs((second >> 11) / 1e6 - time.time()) < 5.0


# ---------------------------------------------------------------------------- per-step order


def test_step_order_takes_each_key_once_and_a_restarted_sender():
    order = StepOrder()
    for key in ((5, 0, 0), (5, 0, 1), (5, 1, 0)):
        assert order.accepts(key)
        order.accept(key)
    assert not order.accepts((5, 1, 0))  # the same message again (a replay)
    assert not order.accepts((5, 0, 0))  # (0, 0) is no exception any more
    assert not order.accepts((4, 9, 9))  # an earlier boot of the sender
    assert order.accepts((6, 0, 0))  # a restarted sender starts over
    assert StepOrder((5, 2, 3)).accepts((5, 2, 4)) and not StepOrder((5, 2, 3)).accepts((5, 2, 3))


# ---------------------------------------------------------------------------- status order


def test_statuses_only_move_forward_per_boot():
    order = freshness.StatusOrder()
    v = {k: AgentStatus(10, k) for k in range(3)}
    assert order.accepts("uav_0", 10, v[0].progress())
    assert order.accepts("uav_0", 10, v[1].progress())
    assert order.accepts("uav_0", 10, v[1].progress())  # the same status again: harmless
    assert not order.accepts("uav_0", 10, v[0].progress())  # an old status replayed
    assert order.accepts("uav_1", 10, v[0].progress())  # senders are apart
    assert order.accepts("uav_0", 11, AgentStatus(11, 0).progress())  # restarted: starts at v0
    assert not order.accepts("uav_0", 10, v[2].progress())  # the boot before it, even with a newer version
    learner = [LearnerStatus(3, through, version).progress() for through, version in ((0, 1), (1, 1), (1, 2))]
    for p in learner:
        assert order.accepts("learner", 3, p)
    assert not order.accepts("learner", 3, learner[1]) and not order.accepts("learner", 3, (0, 5))


def test_recorder_progress_orders_steps_across_episodes():
    seq = [RecorderStatus(1, False, None), RecorderStatus(1, True, None), RecorderStatus(1, True, (0, 0)),
           RecorderStatus(1, True, (0, 60)), RecorderStatus(1, True, (1, 0)), RecorderStatus(1, True, (1, 4))]
    order = freshness.StatusOrder()
    assert all(order.accepts("recorder", s.boot_id, s.progress()) for s in seq)
    for old in seq[:-1]:  # every earlier status replayed
        assert not order.accepts("recorder", old.boot_id, old.progress())
    # after the first step, matched may go off (a move publisher left): not a step back
    assert order.accepts("recorder", 1, RecorderStatus(1, False, (1, 4)).progress())


# ---------------------------------------------------------------------------- the run in the signature


def test_messages_of_an_earlier_run_on_the_same_keys_are_rejected_and_counted(runs):
    a, b = runs
    assert key_files.load_run_id(a) != key_files.load_run_id(b)
    lines = []
    clock = [0.0]
    drops = {"agent": DropCounter(), "sim": DropCounter(), "learner": DropCounter()}
    now = {"agent": auth.agent_auth(True, str(b), 1, drops=drops["agent"], log=lines.append,
                                    clock=lambda: clock[0]),
           "sim": auth.sim_auth(True, str(b), N_UAVS, drops=drops["sim"]),
           "learner": auth.learner_auth(True, str(b), N_UAVS, drops=drops["learner"])}
    old = {"agent": auth.agent_auth(True, str(a), 1), "sim": auth.sim_auth(True, str(a), N_UAVS),
           "learner": auth.learner_auth(True, str(a), N_UAVS), "recorder": auth.recorder_auth(True, str(a))}
    # genuine messages of the earlier run: signed with the very keys this run uses
    assert now["sim"].accept_move(old["agent"].sign_move(_move())) is None
    assert now["agent"].accept_observation(old["sim"].sign_observation(_observation())) is None
    assert now["agent"].accept_parameters(old["learner"].sign_parameters(_params())) is None
    assert now["learner"].accept_experience(old["sim"].sign_experience(_experience())) is None
    assert now["sim"].accept_status("AgentStatus", old["agent"].sign_status([5, 9]), 1) is None
    assert now["sim"].accept_status("LearnerStatus", old["learner"].sign_status([5, 9, 9])) is None
    assert now["sim"].accept_status("RecorderStatus", old["recorder"].sign_status([5, 1, 1, 0, 3])) is None
    assert now["learner"].accept_agent_status(old["agent"].sign_status([5, 9]), 1) is None
    assert drops["sim"].as_dict() == {"auth_other_run": 4}
    assert drops["agent"].as_dict() == {"auth_other_run": 2} and drops["learner"].as_dict() == {
        "auth_other_run": 2}
    assert len(lines) == 1 and "auth_other_run" in lines[0]  # logged at a rate limit
    clock[0] = 2.0
    assert now["agent"].accept_observation(old["sim"].sign_observation(_observation())) is None
    assert len(lines) == 2 and "+1 more" in lines[1]
    # this run's messages pass, and say who sent them
    mv = now["agent"].sign_move(_move())
    assert now["sim"].accept_move(mv) == now["agent"].boot_id
    # a message of this run whose stamp was changed to pass for another boot or run does not verify
    for fresh in (freshness.stamp(now["agent"].run_id, now["agent"].boot_id + 1),
                  freshness.stamp(key_files.load_run_id(a), now["agent"].boot_id)):
        moved = copy.deepcopy(mv)
        moved.signature = fresh + mv.signature[16:]
        assert now["sim"].accept_move(moved) is None
    assert drops["sim"]["auth_bad_signature"] == 2


def test_new_run_keeps_the_keys_and_adds_the_recorders(tmp_path, capsys):
    d = tmp_path / "k"
    key_files.make_keys(d, 1)
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    run = key_files.load_run_id(d)
    for name in ("recorder.sign", "recorder.pub"):  # a folder made before the recorder signed
        (d / name).unlink()
    with pytest.raises(ConfigError, match=r"recorder.pub not found.*--new-run"):
        auth.sim_auth(True, str(d), 1)
    assert keys_cli.main([str(d), "--new-run"]) == 0
    assert "new run" in capsys.readouterr().out
    after = {p.name: p.read_bytes() for p in d.iterdir()}
    assert key_files.load_run_id(d) != run
    assert all(after[n] == before[n] for n in before if n not in ("run.id", "fleet.json", "recorder.sign",
                                                                  "recorder.pub"))
    assert "recorder" in __import__("json").loads(after["fleet.json"])["public_keys"]
    assert auth.sim_auth(True, str(d), 1).recorder_public is not None
    (d / "run.id").unlink()
    with pytest.raises(ConfigError, match=r"agent.key_dir.*run.id not found"):
        auth.agent_auth(True, str(d), 0)
    assert keys_cli.main([str(tmp_path / "none"), "--new-run"]) == 1
