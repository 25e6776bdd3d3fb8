"""All fleet nodes in one process on one executor: lockstep, experiences, parameters, metrics, faults."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fleet_helpers import N_UAVS, STEPS, make_agent, make_learner, make_sim
from qmacn_msgs.msg import EpisodeMetrics, Experience, Move

from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.env.episode_metrics import EpisodeAccumulator, StepMetrics
from qmacn_ros.nodes import qos
from qmacn_ros.seeding import fleet_episode_seed


class Tap:
    """A plain node recording what the fleet publishes."""

    def __init__(self, ros):
        self.node = ros.make_node("tap")
        self.experiences, self.metrics, self.moves = [], [], []
        self.node.create_subscription(Experience, qos.EXPERIENCE, self.experiences.append,
                                      qos.experience_qos())
        self.node.create_subscription(EpisodeMetrics, qos.EPISODE_METRICS, self.metrics.append,
                                      qos.episode_metrics_qos())
        for m in range(N_UAVS):
            self.node.create_subscription(Move, qos.move_topic(m), self.moves.append, qos.move_qos())


def replay_offline(profile: Path, seed: int, episode: int, actions: list[np.ndarray], training: int) -> dict:
    """The metrics of one episode replayed on a fresh offline environment with the fleet's actions
    (``training``: the run's training episodes, which decide the episode's seed)."""
    env = MobileAccessEnv(load_env_config(str(profile)), batch_size=1, seed=0)
    env.reset(episode_seeds=[fleet_episode_seed(seed, episode, training)])
    acc = EpisodeAccumulator(1, env.n_uavs)
    rewards = []
    for a in actions:
        out = env.step(np.asarray(a)[None, :])
        rewards.append(float(out.reward[0]))
        acc.add(StepMetrics.of(out))
    return {"summary": acc.record(episode), "rewards": rewards}


def test_fleet_in_one_process(ros, profile, tmp_path):
    tap = Tap(ros)
    learner = make_learner(ros, profile, tmp_path / "learner.pt")
    agents = [make_agent(ros, profile, m) for m in range(N_UAVS)]
    sim = make_sim(ros, profile)
    assert ros.spin_until(lambda: sim.finished, timeout_s=60.0), sim.statistics()
    assert sim.exit_code == 0
    ros.spin_until(lambda: len(tap.metrics) == 3, timeout_s=5.0)
    stats = sim.statistics()
    assert stats["episodes"] == 3 and stats["steps"] == 3 * STEPS
    assert stats["move_timeouts"] == 0 and stats["dropped_moves"] == {}

    # experiences: training episodes only, every step, actions = the moves the agents sent
    assert [(e.episode, e.step) for e in tap.experiences] == [(e, s) for e in range(2) for s in range(STEPS)]
    assert [e.truncated for e in tap.experiences] == [s == STEPS - 1 for e in range(2) for s in range(STEPS)]
    assert not any(e.terminated for e in tap.experiences)
    moves = {(mv.episode, mv.step, mv.uav_id): mv for mv in tap.moves}
    for exp in tap.experiences:
        assert list(exp.actions) == [moves[(exp.episode, exp.step, m)].action for m in range(N_UAVS)]
    assert all(moves[(2, s, m)].explored is False for s in range(STEPS) for m in range(N_UAVS))

    # parameters flow: the learner trained after each training episode, agents swapped to newer versions
    ros.spin_until(lambda: all(a.version == learner.version for a in agents), timeout_s=5.0)
    assert learner.learner.updates == 2
    assert learner.version == 3  # v1 at start, one publication per update
    assert [a.version for a in agents] == [3] * N_UAVS
    assert max(mv.policy_version for mv in tap.moves if mv.episode == 2) >= 2
    for m, agent in enumerate(agents):
        assert np.array_equal(agent.actor.get_flat_parameters().numpy(),
                              learner.learner.actors[m].get_flat_parameters().numpy())
    assert (tmp_path / "learner.pt").is_file()

    # metrics equal the offline environment replayed with the same seed and actions
    for msg in tap.metrics:
        actions = [np.array([moves[(msg.episode, s, m)].action for m in range(N_UAVS)]) for s in range(STEPS)]
        offline = replay_offline(profile, 3, msg.episode, actions, 2)
        ref = offline["summary"]
        assert msg.steps == STEPS
        assert msg.mode == ("training" if msg.episode < 2 else "inference")
        assert msg.total_reward == pytest.approx(ref.total_reward, rel=1e-12, abs=1e-12)
        assert msg.mean_support_rate == pytest.approx(ref.mean_support_rate)
        assert msg.mean_total_qos == pytest.approx(ref.mean_total_qos)
        assert msg.mean_overlap == pytest.approx(ref.mean_overlap)
        assert list(msg.energy_consumed_j) == pytest.approx(list(ref.energy_consumed_j_per_uav))
        assert list(msg.final_residual_j) == pytest.approx(list(ref.final_residual_j_per_uav))
        if msg.episode < 2:
            rewards = [e.reward for e in tap.experiences if e.episode == msg.episode]
            assert rewards == pytest.approx(offline["rewards"], rel=1e-6)


def test_views_and_markers(ros, profile):
    """UAV states and users for k = 0..T of every episode, markers of UAVs, users and coverage discs."""
    from qmacn_msgs.msg import UavState, UserStates
    from visualization_msgs.msg import Marker, MarkerArray

    tap = ros.make_node("viewer")
    states, users, markers = [], [], []
    tap.create_subscription(UavState, qos.UAV_STATES, states.append, qos.uav_states_qos())
    tap.create_subscription(UserStates, qos.USERS, users.append, qos.users_qos())
    tap.create_subscription(MarkerArray, qos.MARKERS, markers.append, qos.markers_qos())
    agents = [make_agent(ros, profile, m) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=0, inference_episodes=2, wait_for_learner=False,
                   startup_settle_s=0.5)
    assert ros.spin_until(lambda: sim.finished, timeout_s=60.0) and agents
    ros.spin_until(lambda: len(users) == 2 * (STEPS + 1), timeout_s=2.0)
    # best effort on one machine: nothing is lost here, but the test only needs most of it
    keys = {(u.episode, u.step) for u in users}
    assert keys <= {(e, k) for e in range(2) for k in range(STEPS + 1)} and len(keys) >= STEPS
    assert {s.uav_id for s in states} == set(range(N_UAVS))
    s = states[-1]
    assert s.header.frame_id == "map" and s.true_position.z == s.altitude_m > 0
    assert 0.0 <= s.battery_fraction <= 1.0
    u = users[-1]
    assert len(u.positions) == len(u.qos) == len(u.serving_uav) == 8
    assert all(q == 0.0 for q, m in zip(u.qos, u.serving_uav, strict=True) if m == UserStates.NO_UAV)
    assert markers, "no MarkerArray received"
    by_ns = {}
    for mk in markers[-1].markers:
        by_ns.setdefault(mk.ns, []).append(mk)
    assert len(by_ns["uavs"]) == len(by_ns["coverage"]) == N_UAVS
    assert all(mk.type == Marker.CYLINDER and mk.scale.x == pytest.approx(2 * sim.coverage_m)
               for mk in by_ns["coverage"])
    assert 600.0 < sim.coverage_m < 640.0  # MCS0 boresight range ~626 m at 100 m altitude
    (points,) = by_ns["users"]
    assert len(points.points) == len(points.colors) == 8


def test_paced_steps_and_episode_pauses_replay_offline(ros, profile):
    """step_period_s and episode_pause_s (the sim's other opening path): same metrics and per-step views."""
    from qmacn_msgs.msg import UserStates

    tap = Tap(ros)
    users = []
    tap.node.create_subscription(UserStates, qos.USERS, users.append, qos.users_qos())
    agents = [make_agent(ros, profile, m) for m in range(N_UAVS)]
    sim = make_sim(ros, profile, training_episodes=0, inference_episodes=2, wait_for_learner=False,
                   startup_settle_s=0.5, step_period_s=0.02, episode_pause_s=0.1)
    assert ros.spin_until(lambda: sim.finished, timeout_s=60.0) and agents
    ros.spin_until(lambda: len(tap.metrics) == 2 and len(users) == 2 * (STEPS + 1), timeout_s=5.0)
    stats = sim.statistics()
    assert stats["episodes"] == 2 and stats["steps"] == 2 * STEPS and stats["move_timeouts"] == 0
    moves = {(mv.episode, mv.step, mv.uav_id): mv.action for mv in tap.moves}
    views = {(u.episode, u.step): u for u in users}
    assert len(views) >= STEPS  # best effort: most of them arrive
    for msg in tap.metrics:
        actions = [np.array([moves[(msg.episode, s, m)] for m in range(N_UAVS)]) for s in range(STEPS)]
        offline = replay_offline(profile, 3, msg.episode, actions, 0)
        assert msg.total_reward == pytest.approx(offline["summary"].total_reward, rel=1e-12, abs=1e-12)
        assert msg.mean_overlap == pytest.approx(offline["summary"].mean_overlap)
        for k in range(STEPS + 1):  # the view of step k carries the reward of the move that led there
            if (msg.episode, k) in views:
                expected = 0.0 if k == 0 else offline["rewards"][k - 1]
                assert views[(msg.episode, k)].reward == pytest.approx(expected, rel=1e-12, abs=1e-12)
