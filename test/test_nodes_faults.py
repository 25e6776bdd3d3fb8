"""Faults in one process: an agent stopped and restarted, the learner stopped and restarted."""

from __future__ import annotations

import numpy as np
import pytest
from fleet_helpers import N_UAVS, STEPS, make_agent, make_learner, make_sim, stop
from qmacn_msgs.msg import Move

from qmacn_ros.nodes import qos

pytestmark = pytest.mark.slow  # in-process fleets waiting out move timeouts, stopped and restarted nodes


def test_agent_stopped_hovers_and_restarted_gets_latest_parameters(ros, profile, tmp_path):
    moves: list[Move] = []
    tap = ros.make_node("tap")
    tap.create_subscription(Move, qos.move_topic(1), moves.append, qos.move_qos())
    learner = make_learner(ros, profile)
    agents = [make_agent(ros, profile, m) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=4, inference_episodes=1, move_timeout_s=0.5)
    assert ros.spin_until(lambda: learner.version >= 2 and agents[1].version >= 2, timeout_s=30.0)

    stop(ros, agents[1])  # the fleet goes on: UAV 1 hovers after each timeout
    before = sim.loop.lockstep.timeouts_per_uav[1]
    assert ros.spin_until(lambda: sim.loop.lockstep.timeouts_per_uav[1] >= before + 2, timeout_s=30.0)
    assert not sim.finished

    seen = len(moves)
    restarted = make_agent(ros, profile, 1)
    assert restarted.version == 0
    assert ros.spin_until(lambda: restarted.answered > 0, timeout_s=30.0)
    # TRANSIENT_LOCAL: the newest parameters were there before the first answer
    assert restarted.version == learner.version >= 2
    assert ros.spin_until(lambda: sim.finished, timeout_s=60.0)
    assert sim.exit_code == 0
    stats = sim.statistics()
    assert stats["episodes"] == 5 and stats["steps"] == 5 * STEPS
    assert stats["move_timeouts_per_uav"][1] >= 2
    # the restarted agent's moves (its very first may precede the tap's discovery of its publisher)
    assert ros.spin_until(lambda: len(moves) > seen and moves[-1].policy_version == learner.version)
    assert np.array_equal(restarted.actor.get_flat_parameters().numpy(),
                          learner.learner.actors[1].get_flat_parameters().numpy())


def test_learner_restart_resumes_from_checkpoint(ros, profile, tmp_path):
    ckpt = tmp_path / "learner.pt"
    learner = make_learner(ros, profile, ckpt)
    agents = [make_agent(ros, profile, m) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=5, inference_episodes=0, move_timeout_s=0.5)
    assert ros.spin_until(lambda: learner.learner.updates >= 2, timeout_s=30.0)
    updates, version, buffered = learner.learner.updates, learner.version, len(learner.buffer)
    theta = [a.get_flat_parameters().clone() for a in learner.learner.actors]
    phi = learner.learner.critic.get_flat_parameters().clone()
    stop(ros, learner)
    assert ckpt.is_file()

    resumed = make_learner(ros, profile, ckpt)
    assert resumed.learner.updates == updates
    assert len(resumed.buffer) == buffered
    assert resumed.version == version + 1  # republished at start: versions keep increasing
    for m, actor in enumerate(resumed.learner.actors):
        assert actor.get_flat_parameters().equal(theta[m])
    assert resumed.learner.critic.get_flat_parameters().equal(phi)
    assert ros.spin_until(lambda: sim.finished, timeout_s=60.0)
    assert ros.spin_until(lambda: all(a.version == resumed.version for a in agents), timeout_s=10.0)
    assert resumed.learner.updates > updates
    assert resumed.version > version + 1
