"""SimLoop, the sim's control loop, without ROS: every branch driven with a fake clock (no DDS)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fleet_profile import N_UAVS, STEPS

from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.fleet import lockstep
from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.guard import Guard
from qmacn_ros.fleet.peers import Peers
from qmacn_ros.fleet.settings import SimSettings
from qmacn_ros.fleet.sim_effects import ExperienceOut
from qmacn_ros.fleet.sim_loop import DONE, DRAINING, RUNNING, SYNCING, WAITING, SimLoop
from qmacn_ros.interface import topics
from qmacn_ros.interface.profile import env_digest
from qmacn_ros.interface.status import AgentStatus, LearnerStatus, RecorderStatus
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.schema import ConfigError, build, load_section
from qmacn_ros.seeding import fleet_episode_seed

READY = Peers(True, (True,) * N_UAVS, True)


def make_loop(profile, **overrides) -> SimLoop:
    values = dict(seed=3, training_episodes=1, inference_episodes=1, move_timeout_s=1.0,
                  startup_timeout_s=10.0, sync="async")
    values.update(overrides)
    env = MobileAccessEnv(load_env_config(str(profile)), batch_size=1, seed=values["seed"])
    return SimLoop(env, load_section(profile, "training", TrainingConfig), build(SimSettings, values, "sim"))


def kinds(effects) -> list[str]:
    return [type(e).__name__ for e in effects]


def answer(loop, now, actions=(1, 2, 3), version=0):
    """Every UAV's move for the open step; the effects of the last one."""
    episode, step = loop.lockstep.key
    fx = []
    for m, a in enumerate(actions):
        reason, fx = loop.on_move(now, m, episode, step, a, version)
        assert reason is None
    return fx


def started(profile, **overrides) -> tuple[SimLoop, list]:
    loop = make_loop(profile, **overrides)
    fx = loop.tick(0.0, READY)
    return loop, fx


def test_waits_for_peers_then_settles_then_opens_step_zero(profile):
    loop = make_loop(profile, startup_settle_s=1.0)
    assert loop.wants_peers and loop.tick(0.0, Peers(False)) == []
    fx = loop.tick(0.5, READY)
    assert kinds(fx) == ["Log"] and "every peer is up" in fx[0].text and loop.phase == WAITING
    assert loop.tick(1.0, READY) == []
    fx = loop.tick(1.5, READY)
    assert kinds(fx) == ["OpenStep", "Views"] and loop.phase == RUNNING and not loop.wants_peers
    op = fx[0]
    assert (op.episode, op.step, op.explore) == (0, 0, True) and 0.0 <= op.epsilon <= 1.0
    ref = MobileAccessEnv(load_env_config(str(profile)), 1, seed=0).reset(
        episode_seeds=[fleet_episode_seed(3, 0, 1)])
    assert np.array_equal(op.observations, ref.observations[0])
    assert loop.lockstep.key == (0, 0)


def test_startup_timeout_starts_without_peers_and_zero_episodes_finish_at_once(profile):
    loop = make_loop(profile, startup_timeout_s=2.0)
    assert loop.tick(0.0, Peers(False)) == []
    fx = loop.tick(2.0, Peers(False))
    assert kinds(fx) == ["Log", "OpenStep", "Views"] and fx[0].level == "warning"
    loop = make_loop(profile, training_episodes=0, inference_episodes=0)
    assert kinds(loop.tick(0.0, READY)) == ["Log", "Finish"] and loop.phase == DONE


def test_wait_for_recorder_needs_its_matched_status(profile):
    loop = make_loop(profile, wait_for_recorder=True)
    assert loop.tick(0.0, READY) == []
    loop.on_recorder_status(0.1, RecorderStatus(7, False, None))
    assert loop.tick(0.2, READY) == []
    loop.on_recorder_status(0.3, RecorderStatus(7, True, None))
    assert "OpenStep" in kinds(loop.tick(0.4, READY))


def test_a_complete_step_opens_the_next_before_the_experience(profile):
    loop, _ = started(profile)
    fx = answer(loop, 0.01)
    assert kinds(fx) == ["OpenStep", "Views", "ExperienceOut"]
    exp = fx[2]
    assert (exp.episode, exp.step, exp.terminated, exp.truncated) == (0, 0, False, False)
    assert list(exp.actions) == [1, 2, 3]
    assert (fx[0].episode, fx[0].step) == (0, 1) and (fx[1].episode, fx[1].step) == (0, 1)
    env = MobileAccessEnv(load_env_config(str(profile)), 1, seed=0)
    env.reset(episode_seeds=[fleet_episode_seed(3, 0, 1)])
    out = env.step(np.array([[1, 2, 3]]))
    assert exp.reward == float(out.reward[0]) and np.array_equal(fx[0].observations, out.observations[0])
    assert loop.stats.steps_done == 1 and loop.stats.latencies == [pytest.approx(0.01)]


def test_episode_end_publishes_the_last_state_and_metrics_then_inference(profile):
    loop, _ = started(profile)
    for k in range(STEPS - 1):
        answer(loop, 0.01 * (k + 1))
    fx = answer(loop, 0.1, version=2)
    assert kinds(fx) == ["ExperienceOut", "Views", "MetricsOut", "Log", "OpenStep", "Views"]
    assert fx[0].truncated and not fx[0].terminated and (fx[1].episode, fx[1].step) == (0, STEPS)
    summary = fx[2].summary
    assert (summary.episode, summary.mode, summary.steps, summary.policy_version) == (0, "training", STEPS, 2)
    assert (fx[4].episode, fx[4].step, fx[4].explore, fx[4].epsilon) == (1, 0, False, 0.0)
    for _ in range(STEPS - 1):
        assert "ExperienceOut" not in kinds(answer(loop, 0.2))  # inference: no experiences
    fx = answer(loop, 0.3)
    assert kinds(fx) == ["Views", "MetricsOut", "Log", "Finish"] and loop.phase == DONE
    stats = loop.statistics(1.0)
    assert stats["episodes"] == 2 and stats["steps"] == 2 * STEPS and stats["wall_s"] == pytest.approx(0.3)
    assert [e["mode"] for e in stats["per_episode"]] == ["training", "inference"]


def test_move_timeout_plays_hover_and_counts(profile):
    loop, _ = started(profile)
    loop.on_move(0.1, 0, 0, 0, 4, 0)
    assert loop.tick(0.5) == []
    fx = loop.tick(1.0)
    assert kinds(fx)[0] == "Log" and fx[0].throttle and "UAV(s) [1, 2]" in fx[0].text
    exp = next(e for e in fx if isinstance(e, ExperienceOut))
    assert list(exp.actions) == [4, lockstep.HOVER, lockstep.HOVER]
    assert loop.lockstep.timeouts_per_uav.tolist() == [0, 1, 1]


def test_moves_dropped_with_their_reason(profile):
    loop, _ = started(profile)
    assert loop.on_move(0.0, 9, 0, 0, 1, 0) == (lockstep.UNKNOWN_UAV, [])
    assert loop.on_move(0.0, 0, 0, 1, 1, 0) == (lockstep.FUTURE_STEP, [])
    answer(loop, 0.1)
    assert loop.on_move(0.2, 0, 0, 0, 1, 0) == (lockstep.STALE_STEP, [])


def test_pause_and_step_period_delay_the_next_open(profile):
    loop, _ = started(profile, episode_pause_s=5.0, step_period_s=0.5)
    fx = answer(loop, 0.1)
    assert kinds(fx) == ["ExperienceOut"]  # paced: the next step opens 0.5 s after the last one opened
    assert loop.tick(0.4) == [] and kinds(loop.tick(0.5)) == ["OpenStep", "Views"]
    for k in range(1, STEPS):
        answer(loop, 1.0 * k)
        loop.tick(1.0 * k + 0.5)
    assert loop.episode == 1 and not loop.lockstep.is_open
    assert loop.tick(STEPS - 1 + 4.9) == []
    assert kinds(loop.tick(STEPS - 1 + 5.0)) == ["OpenStep", "Views"]


def test_sync_waits_for_the_learner_and_every_agent(profile):
    loop, fx = started(profile, sync="episode", training_episodes=2, sync_timeout_s=30.0)
    assert kinds(fx) == ["Log"] and loop.phase == SYNCING and loop.wants_peers
    assert loop.sync_missing() == ["the learner's status", "agents [0, 1, 2] on v0"]
    assert loop.on_learner_status(0.1, LearnerStatus(11, 0, 1)) == []
    for m in range(N_UAVS - 1):
        assert loop.on_agent_status(0.2, m, AgentStatus(20 + m, 1)) == []
    assert loop.sync_missing() == ["agents [2] on v1"]
    fx = loop.on_agent_status(0.3, 2, AgentStatus(22, 1))
    assert kinds(fx) == ["OpenStep", "Views"] and loop.phase == RUNNING
    for _k in range(STEPS):
        fx = answer(loop, 0.5, version=1)
    assert loop.phase == SYNCING and "OpenStep" not in kinds(fx)
    assert loop.sync_missing() == ["the learner (has episodes < 0, needs < 1)"]
    loop.on_learner_status(0.6, LearnerStatus(11, 1, 2))  # trained on episode 0, published v2
    assert loop.sync_missing() == ["agents [0, 1, 2] on v2"]
    for m in range(N_UAVS):
        fx = loop.on_agent_status(0.7, m, AgentStatus(20 + m, 2))
    assert kinds(fx) == ["OpenStep", "Views"] and loop.episode == 1
    stats = loop.statistics(1.0)
    assert stats["sync_waits"] == 2 and stats["sync_wait_s"] == pytest.approx(0.3 + 0.2)
    assert stats["restarts_seen"] == {}


def test_sync_drops_moves_of_older_parameters_and_async_takes_them(profile):
    """An agent that rejoins (link flap, restart) may answer before the episode's packets reach it: with
    sync its move is dropped and the UAV hovers, so the episode is played by one version."""
    loop, _ = started(profile, sync="episode", training_episodes=2, sync_timeout_s=30.0)
    loop.on_learner_status(0.0, LearnerStatus(11, 0, 1))
    for m in range(N_UAVS - 1):
        loop.on_agent_status(0.0, m, AgentStatus(m, 1))
    loop.tick(0.0, Peers(True, (True, True, False), True))  # agent 2 absent: not waited for
    assert loop.phase == RUNNING and loop.lockstep.min_version == 1
    episode, step = loop.lockstep.key
    assert loop.on_move(0.1, 2, episode, step, 1, 0) == (lockstep.OLD_PARAMETERS, [])
    for m in range(N_UAVS - 1):
        loop.on_move(0.1, m, episode, step, 1, 1)
    fx = loop.tick(1.1)  # UAV 2 hovers: a timeout
    assert "OpenStep" in kinds(fx) and loop.lockstep.timeouts_per_uav.tolist() == [0, 0, 1]
    loose, _ = started(profile, sync="async")
    loose.on_learner_status(0.0, LearnerStatus(11, 0, 3))
    assert loose.lockstep.min_version == 0
    assert loose.on_move(0.1, 0, *loose.lockstep.key, 1, 0)[0] is None


def test_sync_accepts_a_restarted_learner_and_skips_absent_peers(profile):
    loop, _ = started(profile, sync="episode", training_episodes=2)
    loop.on_learner_status(0.0, LearnerStatus(11, 0, 1))
    for m in range(N_UAVS):
        loop.on_agent_status(0.0, m, AgentStatus(m, 1))
    for _k in range(STEPS):
        answer(loop, 0.5, version=1)
    assert loop.phase == SYNCING
    loop.on_learner_status(1.0, LearnerStatus(99, 0, 2))  # a new learner: cannot acknowledge episode 0
    assert loop.sync_missing() == ["agents [0, 1, 2] on v2"]
    loop.tick(1.1, Peers(True, (True, False, False), True))  # agents 1, 2 gone: not waited for
    fx = loop.on_agent_status(1.2, 0, AgentStatus(0, 2))
    assert "OpenStep" in kinds(fx)
    assert loop.statistics(2.0)["restarts_seen"] == {"learner": 1}


def test_inference_only_waits_for_the_learners_version(profile):
    # a policy file is the learner's v1 before any agent starts: no step may fly v0 because the sim
    # had not yet heard the learner's status (a fast machine raced that once)
    loop, _ = started(profile, sync="episode", training_episodes=0, sync_timeout_s=30.0)
    assert loop.phase == SYNCING and loop.sync_missing() == ["the learner's status", "agents [0, 1, 2] on v0"]
    for m in range(N_UAVS):
        assert loop.on_agent_status(0.1, m, AgentStatus(m, 0)) == []   # on v0: would have started before
    assert loop.sync_missing() == ["the learner's status"]
    assert loop.on_learner_status(0.2, LearnerStatus(11, 0, 1)) == []
    assert loop.sync_missing() == ["agents [0, 1, 2] on v1"]
    for m in range(N_UAVS):
        fx = loop.on_agent_status(0.3, m, AgentStatus(m, 1))
    assert "OpenStep" in kinds(fx) and loop.phase == RUNNING


def test_sync_without_a_learner_and_sync_timeout(profile):
    loop = make_loop(profile, sync="episode", sync_timeout_s=3.0)
    loop.tick(0.0, Peers(True, (True,) * N_UAVS, False))  # no learner status publisher
    assert loop.sync_missing() == ["agents [0, 1, 2] on v0"]
    assert loop.tick(2.9, Peers(True, (True,) * N_UAVS, False)) == []
    fx = loop.tick(3.0, Peers(True, (True,) * N_UAVS, False))
    assert kinds(fx) == ["Log", "OpenStep", "Views"] and "starting anyway" in fx[0].text
    assert loop.statistics(3.0)["sync_timeouts"] == 1


def test_async_mode_never_waits(profile):
    loop, fx = started(profile, sync="async", training_episodes=2)
    assert "OpenStep" in kinds(fx)
    for _k in range(STEPS):
        fx = answer(loop, 0.1)
    assert "OpenStep" in kinds(fx) and loop.episode == 1


def test_backpressure_holds_until_the_recorder_catches_up_or_goes_silent(profile):
    loop, _ = started(profile, max_steps_ahead=2, recorder_timeout_s=5.0, training_episodes=3)
    loop.on_recorder_status(0.0, RecorderStatus(5, True, (0, 0)))
    assert "OpenStep" in kinds(answer(loop, 0.1))  # state 1: 1 ahead of the recorder's state 0
    assert "OpenStep" in kinds(answer(loop, 0.15))  # state 2: 2 ahead
    fx = answer(loop, 0.2)  # state 3 would be 3 ahead: held
    assert "OpenStep" not in kinds(fx) and not loop.lockstep.is_open
    assert loop.tick(0.3) == []
    fx = loop.on_recorder_status(0.4, RecorderStatus(5, True, (0, 1)))
    assert kinds(fx) == ["OpenStep", "Views"] and (fx[0].episode, fx[0].step) == (0, 3)
    answer(loop, 0.5)  # held again, the recorder stays silent
    assert loop.tick(5.3) == []
    fx = loop.tick(5.4)
    assert kinds(fx) == ["Log", "OpenStep", "Views"] and "silent" in fx[0].text
    stats = loop.statistics(6.0)
    assert stats["backpressure_waits"] == 2 and stats["backpressure_timeouts"] == 1
    assert stats["backpressure_wait_s"] == pytest.approx(0.2 + 4.9)
    loop.on_recorder_status(6.0, RecorderStatus(6, True, (0, 3)))  # restarted recorder
    assert loop.statistics(6.0)["restarts_seen"] == {"recorder": 1}


def test_all_uavs_dead_advance_without_moves(profile):
    loop = make_loop(profile, step_period_s=1.0)
    loop.tick(0.0, READY)
    answer(loop, 0.1)
    loop.current.info.alive[0][:] = False  # as if every battery were empty before the next step
    fx = loop.tick(1.0)
    assert kinds(fx)[:3] == ["OpenStep", "Views", "ExperienceOut"] and not fx[0].alive.any()
    assert not loop.lockstep.is_open and loop.stats.steps_done == 2  # advanced at once, nobody waited for


def test_done_line_and_summary_file(profile, tmp_path):
    import json

    from qmacn_ros.fleet.sim_summary import done_line, report, write_summary

    loop, _ = started(profile, training_episodes=0, inference_episodes=1)
    for k in range(STEPS):
        answer(loop, 0.1 * (k + 1))
    drops, guard = DropCounter(), Guard(enabled=False)
    for _ in range(2):
        drops.add("stale_step")
    stats = loop.statistics(1.0, drops, guard)  # with the node's drops and authentication, after the rest
    assert list(stats)[-3:] == ["dropped_moves", "authenticated", "auth_rejections"]
    assert stats["dropped_moves"] == {"stale_step": 2} and stats["authenticated"] is False
    assert stats["auth_rejections"] == {} and "dropped_moves" not in loop.statistics(1.0)
    line = done_line(stats)
    assert line.startswith(f"done: 1 episodes, {STEPS} steps") and "2 dropped moves" in line
    assert "restarts seen none" in line
    write_summary(tmp_path / "sub" / "summary.json", stats)
    assert json.loads((tmp_path / "sub" / "summary.json").read_text())["steps"] == STEPS
    assert not list((tmp_path / "sub").glob("*.tmp"))
    assert report(stats) == line and report(stats, tmp_path / "r.json") == line
    assert json.loads((tmp_path / "r.json").read_text())["steps"] == STEPS


def test_from_profile_builds_the_env_the_training_section_and_checks_the_depths(profile, monkeypatch):
    values = dict(seed=3, training_episodes=1, inference_episodes=1, move_timeout_s=1.0,
                  startup_timeout_s=10.0, sync="async")
    loop, ref = SimLoop.from_profile(profile, build(SimSettings, values, "sim")), make_loop(profile)
    assert loop.env.config == ref.env.config and loop.training == ref.training
    first, again = (x.env.reset(episode_seeds=[5]).observations for x in (loop, ref))
    np.testing.assert_array_equal(first, again)
    assert loop.env_digest == env_digest(load_env_config(str(profile)))
    assert loop.tick_period_s == 0.05 and make_loop(profile, move_timeout_s=0.1).tick_period_s == 0.025
    monkeypatch.setattr(topics, "UAV_STATES", dataclasses.replace(topics.UAV_STATES, depth=100, steps=0))
    # 52 steps of 3 UAVs do not fit 100
    with pytest.raises(ConfigError, match=r"sim\.max_steps_ahead: 50 steps of 3 UavState"):
        SimLoop.from_profile(profile, build(SimSettings, {**values, "max_steps_ahead": 50}, "sim"))


def test_peers_judged_from_the_graph_counts(profile):
    from qmacn_ros.fleet.peers import PeerCounts

    def counts(obs=1, exp=1, views=0, params=1, moves=1, agents=(1, 1, 1), learner=1):
        return PeerCounts((obs,) * N_UAVS, exp, (views,) * 3, params, (moves,) * N_UAVS, agents, learner)

    loop = make_loop(profile, wait_for_recorder=False)
    assert loop.peers(counts()) == Peers(True, (True, True, True), True)
    assert not loop.peers(counts(params=0)).ready and not loop.peers(counts(exp=0)).ready  # the learner
    assert not loop.peers(counts(obs=0)).ready and not loop.peers(counts(moves=0)).ready  # an agent
    no_status = loop.peers(counts(agents=(1, 0, 1)))  # agent 1's status publisher not yet discovered
    assert not no_status.ready and no_status.agents == (True, False, True)
    assert not loop.peers(counts(learner=0)).ready and loop.peers(counts(learner=0)).learner is False
    untrained = make_loop(profile, wait_for_recorder=False, training_episodes=0)
    assert untrained.peers(counts(exp=0)).ready  # inference: no experience subscriber needed
    assert not untrained.peers(counts(params=0, exp=0)).ready  # ... but the learner names the version
    assert not untrained.peers(counts(exp=0, learner=0)).ready
    alone = make_loop(profile, wait_for_recorder=False, training_episodes=0, wait_for_learner=False)
    assert alone.peers(counts(params=0, exp=0, learner=0)).ready
    recorded = make_loop(profile, wait_for_recorder=True)
    assert not recorded.peers(counts()).ready and not recorded.peers(counts(obs=2, exp=2)).ready
    assert recorded.peers(counts(obs=2, exp=2, views=1)).ready
    assert "3 UAVs, 8 users, 4 steps per episode, 1 training + 1 inference episodes" in loop.describe()


def test_on_status_dispatches_by_type(profile):
    loop = make_loop(profile, sync="episode")
    loop.on_status(0.0, LearnerStatus(7, 1, 0), -1)
    loop.on_status(0.0, AgentStatus(8, 1), 2)
    loop.on_status(0.0, RecorderStatus(9, True, None))
    assert loop.learner.boot_id == 7 and loop.agents[2].version == 1 and loop.recorder.boot_id == 9


def test_backpressure_holds_each_step_at_most_recorder_timeout_s(profile):
    """A recorder that keeps reporting but never catches up (or a stuck one) holds a step no longer than
    recorder_timeout_s: then the step opens, logged and counted."""
    loop, _ = started(profile, max_steps_ahead=1, recorder_timeout_s=2.0, training_episodes=3)
    loop.on_recorder_status(0.0, RecorderStatus(5, True, (0, 0)))
    assert "OpenStep" in kinds(answer(loop, 0.1))
    assert "OpenStep" not in kinds(answer(loop, 0.2))  # held from 0.2
    for t in (0.5, 1.0, 1.5, 2.1):  # it keeps reporting the same step: not silent
        assert loop.on_recorder_status(t, RecorderStatus(5, True, (0, 0))) == []
        assert loop.tick(t) == []
    fx = loop.tick(2.2)
    assert kinds(fx) == ["Log", "OpenStep", "Views"] and "recorder_timeout_s" in fx[0].text
    stats = loop.statistics(2.2)
    assert stats["backpressure_timeouts"] == 1 and stats["backpressure_wait_s"] == pytest.approx(2.0)


def test_after_the_last_state_the_sim_waits_for_the_recorder_to_write_it(profile):
    """Draining: the last step played, Finish comes only once the recorder reports the last state written
    (or after recorder_timeout_s of no progress, logged and counted); the run's wall time ends at the
    last step, not after the wait."""
    loop, _ = started(profile, max_steps_ahead=50, recorder_timeout_s=5.0, training_episodes=0)
    loop.on_recorder_status(0.0, RecorderStatus(5, True, (0, 0)))
    for _k in range(STEPS):
        fx = answer(loop, 0.1)
    assert "Finish" not in kinds(fx) and "MetricsOut" in kinds(fx) and loop.phase == DRAINING
    assert loop.on_recorder_status(0.5, RecorderStatus(5, True, (0, STEPS - 1))) == []  # one state short
    assert loop.tick(0.6) == [] and loop.phase == DRAINING
    assert kinds(loop.on_recorder_status(0.7, RecorderStatus(5, True, (0, STEPS)))) == ["Finish"]
    stats = loop.statistics(9.0)
    assert loop.phase == DONE and stats["wall_s"] == pytest.approx(0.1) and stats["final_drain_s"] == 0.6
    assert stats["backpressure_timeouts"] == 0

    stuck, _ = started(profile, max_steps_ahead=50, recorder_timeout_s=5.0, training_episodes=0)
    stuck.on_recorder_status(0.0, RecorderStatus(5, True, (0, 0)))
    for _k in range(STEPS):
        answer(stuck, 0.1)
    assert stuck.on_recorder_status(4.0, RecorderStatus(5, True, (0, 1))) == [] and stuck.tick(5.0) == []
    fx = stuck.tick(5.1)  # reporting, but no nearer the end for recorder_timeout_s: finish anyway
    assert kinds(fx) == ["Log", "Finish"] and f"{STEPS - 1} states behind" in fx[0].text
    assert stuck.statistics(6.0)["backpressure_timeouts"] == 1

    unrecorded, _ = started(profile, training_episodes=0)  # no recorder reports: nothing to wait for
    for _k in range(STEPS):
        fx = answer(unrecorded, 0.1)
    assert kinds(fx)[-1] == "Finish" and unrecorded.phase == DONE
