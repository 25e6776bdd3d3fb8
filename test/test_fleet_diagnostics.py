"""The fleet's /diagnostics judging (qmacn_ros/fleet/diagnostics.py), without ROS: numbers in, levels out."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from fleet_profile import N_UAVS
from test_fleet_sim_loop import answer, started

from qmacn_ros.fleet import diagnostics as d
from qmacn_ros.fleet.lockstep import Lockstep
from qmacn_ros.schema import ConfigError, build, load_yaml

SIM = d.SimDiagnostics()  # timeouts WARN 1, ERROR 3; move wait 10 s; sync 10 s; held 5 s
UAV = d.UavHealth(alive=True, consecutive_timeouts=0, timeouts=0, waiting_s=0.0, version=2)


def sim_health(**changes) -> d.SimHealth:
    base = d.SimHealth(at=10.0, phase="running", episode=1, step=4, steps=100, latency_count=100,
                       latency_mean_ms=2.0, latency_max_ms=5.0, move_timeouts=0, rejected=0, sync_waits=1,
                       sync_timeouts=0, sync_waited_s=0.0, sync_missing=(), held_s=0.0, backpressure_waits=0,
                       backpressure_timeouts=0, steps_ahead=3, recorder_silent=False, uavs=(UAV, UAV))
    return dataclasses.replace(base, **changes)


def by_name(statuses) -> dict[str, d.Status]:
    return {s.name: s for s in statuses}


def test_status_takes_the_worst_check_and_names_the_failed_ones_worst_first():
    s = d.status("n: x", "hw", [(d.WARN, "slow"), (d.OK, "fine"), (d.ERROR, "broken")], "all good",
                 {"rate": 2.0 / 3.0, "on": True, "n": 7})
    assert (s.level, s.message, s.hardware_id) == (d.ERROR, "broken; slow", "hw")
    assert s.values == (("rate", "0.6667"), ("on", "true"), ("n", "7"))
    assert d.status("n: x", "hw", [(d.OK, "fine")], "all good", {}).message == "all good"


@pytest.mark.parametrize(("consecutive", "waiting_s", "level"), [
    (0, 0.0, d.OK), (1, 0.0, d.WARN), (2, 0.5, d.WARN), (3, 0.0, d.ERROR), (0, 9.9, d.OK),
    (0, 10.0, d.ERROR)])
def test_a_uavs_agent_turns_warn_then_error_with_consecutive_timeouts_or_a_long_wait(consecutive, waiting_s,
                                                                                     level):
    u = dataclasses.replace(UAV, consecutive_timeouts=consecutive, timeouts=consecutive + 4,
                            waiting_s=waiting_s)
    s = d.judge_uav(2, u, SIM)
    assert (s.name, s.hardware_id, s.level) == ("sim: uav_2 agent", "uav_2", level)
    values = dict(s.values)
    assert values["consecutive move timeouts"] == str(consecutive) and values["move timeouts"] == str(
        consecutive + 4) and values["policy version"] == "2"
    if consecutive >= 1:
        assert f"no move in the last {consecutive} steps" in s.message
    dead = d.judge_uav(2, dataclasses.replace(u, alive=False), SIM)
    assert dead.level == d.OK and "battery empty" in dead.message  # a dead UAV moves no more: not a fault


def test_sim_rates_and_news_are_of_the_window_since_the_report_before():
    before = sim_health()
    now = sim_health(at=12.0, steps=150, move_timeouts=3, rejected=2)
    lockstep = by_name(d.judge_sim(now, before, SIM))["sim: lockstep"]
    values = dict(lockstep.values)
    assert values["steps/s"] == "25" and values["move timeouts since last report"] == "3"  # 50 steps in 2 s
    assert lockstep.level == d.WARN
    assert lockstep.message == ("3 move timeouts since the last report; "
                                "2 messages rejected since the last report")
    calm = by_name(d.judge_sim(sim_health(at=13.0, steps=160, move_timeouts=3, rejected=2), now, SIM))
    assert calm["sim: lockstep"].level == d.OK
    assert calm["sim: lockstep"].message == "running: episode 1 step 4, 10.0 steps/s"
    first = by_name(d.judge_sim(before, None, SIM))["sim: lockstep"]  # no window yet
    assert dict(first.values)["steps/s"] == "0" and first.level == d.OK


def test_sim_lists_its_rejections_by_reason():
    """The admission's reasons (#26 item 3) beside the authentication's, as the agents list theirs."""
    now = sim_health(rejected=3, rejected_by_reason={"size_limit": 2, "auth_bad_signature": 1})
    values = dict(by_name(d.judge_sim(now, None, SIM))["sim: lockstep"].values)
    assert values["rejected messages"] == "3"
    assert values["rejected: size_limit"] == "2" and values["rejected: auth_bad_signature"] == "1"


def test_sync_and_backpressure_levels_follow_their_thresholds():
    statuses = by_name(d.judge_sim(sim_health(sync_waited_s=9.0, sync_missing=("agents [1] on v3",)), None,
                                   SIM))
    assert statuses["sim: sync"].level == d.OK and "agents [1] on v3" in statuses["sim: sync"].message
    statuses = by_name(d.judge_sim(sim_health(sync_waited_s=10.0, sync_missing=("agents [1] on v3",)), None,
                                   SIM))
    assert statuses["sim: sync"].level == d.WARN
    assert statuses["sim: sync"].message == "episode 1 has waited 10.0 s for agents [1] on v3"
    assert by_name(d.judge_sim(sim_health(sync_timeouts=1), None, SIM))["sim: sync"].level == d.WARN
    held = by_name(d.judge_sim(sim_health(held_s=5.0, steps_ahead=21), None, SIM))["sim: backpressure"]
    assert held.level == d.WARN and held.message == "held 5.0 s: the recorder is 21 states behind"
    assert by_name(d.judge_sim(sim_health(held_s=4.9), None, SIM))["sim: backpressure"].level == d.OK
    silent = by_name(d.judge_sim(sim_health(recorder_silent=True), None, SIM))["sim: backpressure"]
    assert silent.level == d.ERROR
    assert by_name(d.judge_sim(sim_health(steps_ahead=None), None, SIM))[
        "sim: backpressure"].message == "no recorder reports"
    names = [s.name for s in d.judge_sim(sim_health(), None, SIM)]
    assert names == ["sim: lockstep", "sim: sync", "sim: backpressure", "sim: uav_0 agent",
                     "sim: uav_1 agent"]


def agent_health(**changes) -> d.AgentHealth:
    base = d.AgentHealth(at=5.0, uav_id=1, version=3, newest_version=4, answered=40, latency_mean_ms=1.5,
                         latency_max_ms=3.0, rejected={})
    return dataclasses.replace(base, **changes)


@pytest.mark.parametrize(("worst_ms", "level"), [(249.0, d.OK), (250.0, d.WARN), (999.0, d.WARN),
                                                 (1000.0, d.ERROR), (None, d.OK)])
def test_agent_latency_levels(worst_ms, level):
    (s,) = d.judge_agent(agent_health(latency_max_ms=worst_ms), None, d.AgentDiagnostics())
    assert (s.name, s.hardware_id, s.level) == ("uav_1/agent: policy", "uav_1", level)
    values = dict(s.values)
    assert values["policy version"] == "3" and values["newest version"] == "4"
    assert values["inference latency max (ms)"] == ("none" if worst_ms is None else f"{worst_ms:.2f}")


def test_agent_rejections_warn_only_when_new():
    before = agent_health(rejected={"bad_signature": 2})
    now = agent_health(at=6.0, answered=50, rejected={"bad_signature": 2, "stale_step": 1})
    (s,) = d.judge_agent(now, before, d.AgentDiagnostics())
    assert s.level == d.WARN and s.message == "1 messages rejected since the last report (bad_signature 2, " \
                                              "stale_step 1)"
    values = dict(s.values)
    assert values["rejected messages"] == "3" and values["rejected: stale_step"] == "1"
    assert values["answers since last report"] == "10"
    (again,) = d.judge_agent(dataclasses.replace(now, at=7.0), now, d.AgentDiagnostics())
    assert again.level == d.OK
    assert again.message == "flying v3: 0 answers since the last report, inference 1.50 ms"
    idle = dataclasses.replace(now, at=8.0, latency_mean_ms=None, latency_max_ms=None)  # nothing answered
    assert d.judge_agent(idle, now, d.AgentDiagnostics())[0].message == ("flying v3: 0 answers since the "
                                                                          "last report")


def test_learner_reports_buffer_losses_and_errors_on_a_non_finite_loss():
    h = d.LearnerHealth(at=1.0, version=2, updates=7, experiences=30, episodes=3, buffer=30, capacity=100,
                        learning_starts=40, losses={"critic": 0.25, "actor_0": -1.5}, rejected={})
    (s,) = d.judge_learner(h, None, d.LearnerDiagnostics())
    assert s.level == d.OK and s.message == "filling the replay buffer (30 of 40 transitions)"
    values = dict(s.values)
    assert values["loss critic"] == "0.25" and values["buffer size"] == "30" and values["updates"] == "7"
    (s,) = d.judge_learner(dataclasses.replace(h, buffer=50), None, d.LearnerDiagnostics())
    assert s.message == "v2: 7 updates, buffer 50/100"
    (s,) = d.judge_learner(dataclasses.replace(h, losses={"critic": math.nan}), None, d.LearnerDiagnostics())
    assert s.level == d.ERROR and s.message == "non-finite loss: critic"


def test_recorder_backlog_flush_age_and_write_errors():
    h = d.RecorderHealth(at=1.0, bag="/b", written=120, flushed=100, pending_bytes=2048, flush_age_s=0.4,
                         written_step=(2, 5), flushed_step=(2, 4), topics=20, not_recorded=(), write_errors=0)
    r = d.RecorderDiagnostics()
    (s,) = d.judge_recorder(h, None, r)
    values = dict(s.values)
    assert s.level == d.OK and values["backlog (messages)"] == "20" and values["backlog (bytes)"] == "2048"
    assert values["written step"] == "episode 2 step 5" and values["flushed step"] == "episode 2 step 4"
    assert d.judge_recorder(dataclasses.replace(h, flush_age_s=5.0), None, r)[0].level == d.WARN
    failing = dataclasses.replace(h, at=2.0, write_errors=3)
    (s,) = d.judge_recorder(failing, h, r)
    assert s.level == d.ERROR and s.message == "3 messages could not be written since the last report"
    assert d.judge_recorder(dataclasses.replace(failing, at=3.0), failing, r)[0].level == d.WARN  # earlier
    unknown = dataclasses.replace(h, not_recorded=("/x",))
    assert d.judge_recorder(unknown, None, r)[0].message == "not recording /x"
    oversized = dataclasses.replace(h, at=2.0, rejected={"size_limit": 3, "cdr_malformed": 1})
    (s,) = d.judge_recorder(oversized, h, r)
    values = dict(s.values)
    assert s.level == d.WARN
    assert s.message == "4 messages rejected since the last report (cdr_malformed 1, size_limit 3)"
    assert values["rejected messages"] == "4" and values["rejected: size_limit"] == "3"
    assert d.judge_recorder(dataclasses.replace(oversized, at=3.0), oversized, r)[0].level == d.OK  # none new


def test_thresholds_are_validated_with_their_names():
    assert build(d.SimDiagnostics, {}, "sim").diagnostics_period_s == 1.0
    with pytest.raises(ConfigError, match=r"sim\.diagnostics_period_s"):
        build(d.SimDiagnostics, {"diagnostics_period_s": 0.0}, "sim")
    with pytest.raises(ConfigError, match=r"sim\.diagnostics_timeouts_error: must be >= "):
        build(d.SimDiagnostics, {"diagnostics_timeouts_warn": 4, "diagnostics_timeouts_error": 3}, "sim")
    with pytest.raises(ConfigError, match=r"agent\.diagnostics_latency_error_ms"):
        build(d.AgentDiagnostics, {"diagnostics_latency_error_ms": 10.0}, "agent")


def test_lockstep_counts_consecutive_timeouts_per_uav():
    lock = Lockstep(3, 5, 1.0)
    moves = [(0, 1), (0,), (0,), (0, 1, 2)]  # who answers steps 0..3 (UAV 2 is dead until step 3)
    alive = [(True, True, False)] * 3 + [(True, True, True)]
    seen = []
    for step, (answering, live) in enumerate(zip(moves, alive, strict=True)):
        lock.open(0, step, live, float(step))
        for m in answering:
            assert lock.offer(m, 0, step, 1, 0) is None
        assert lock.open_for(step + 0.25) == 0.25
        lock.close(step + 1.0)
        seen.append(lock.consecutive_timeouts.tolist())
    assert seen == [[0, 0, 0], [0, 1, 0], [0, 2, 0], [0, 0, 0]]
    assert lock.timeouts_per_uav.tolist() == [0, 2, 0] and lock.open_for(9.0) == 0.0


def test_the_sim_loops_health_names_the_silent_uav(profile):
    loop, _ = started(profile, move_timeout_s=1.0)
    reporter = d.Reporter(lambda now, before: d.judge_sim(now, before, SIM))
    now = 0.0
    for _ in range(3):  # UAV 1 never answers: three steps close on the move timeout
        for m in (0, 2):
            episode, step = loop.lockstep.key
            assert loop.on_move(now, m, episode, step, 1, 0)[0] is None
        now += 1.0
        loop.tick(now)
    waiting = d.sim_health(loop, now + 0.5, 0, None)
    assert waiting.uavs[1].waiting_s == 0.5 and waiting.uavs[0].waiting_s == 0.5  # nobody answered step 3 yet
    statuses = by_name(reporter(d.sim_health(loop, now + 0.5, 0, None)))
    assert statuses["sim: uav_1 agent"].level == d.ERROR  # 3 consecutive timeouts
    assert dict(statuses["sim: uav_1 agent"].values)["consecutive move timeouts"] == "3"
    assert statuses["sim: uav_0 agent"].level == d.OK and statuses["sim: uav_2 agent"].level == d.OK
    assert dict(statuses["sim: lockstep"].values)["move timeouts"] == "3"
    answer(loop, now + 0.6, actions=(1, 1, 1))  # it answers again: OK at once
    again = by_name(reporter(d.sim_health(loop, now + 1.0, 0, reporter.before)))
    assert again["sim: uav_1 agent"].level == d.OK
    assert len(loop.lockstep.consecutive_timeouts) == N_UAVS


def test_fleet_yaml_sets_every_threshold_to_its_default():
    """config/fleet.yaml lists each node's diagnostics_* parameters (documented there) at their defaults."""
    data = load_yaml(Path(__file__).resolve().parents[1] / "config" / "fleet.yaml")
    for key, cls in (("sim", d.SimDiagnostics), ("/**/agent", d.AgentDiagnostics),
                     ("learner", d.LearnerDiagnostics), ("recorder", d.RecorderDiagnostics)):
        section = {k: v for k, v in data[key]["ros__parameters"].items() if k.startswith("diagnostics_")}
        assert set(section) == {f.name for f in dataclasses.fields(cls)}, key
        assert build(cls, section, key) == cls(), key


def test_the_sim_loops_waits_backpressure_and_the_recorders_lead(profile):
    from qmacn_ros.interface.status import RecorderStatus

    loop, _ = started(profile, max_steps_ahead=2, recorder_timeout_s=5.0, training_episodes=3)
    assert d.sim_waits(loop, 0.0) == (0.0, 0.0, None, False)  # no recorder report yet
    loop.on_recorder_status(0.0, RecorderStatus(5, True, (0, 0)))
    answer(loop, 0.1)
    answer(loop, 0.15)
    answer(loop, 0.2)  # state 3 would be 3 ahead of the recorder's state 0: held from 0.2
    sync_waited, held, ahead, silent = d.sim_waits(loop, 1.2)
    assert (sync_waited, ahead, silent) == (0.0, 3, False) and held == pytest.approx(1.0)
    statuses = by_name(d.judge_sim(d.sim_health(loop, 5.3, 0, None), None, SIM))
    assert statuses["sim: backpressure"].level == d.WARN  # held 5.1 s >= 5 s
    assert statuses["sim: backpressure"].message == "held 5.1 s: the recorder is 3 states behind"
    loop.tick(5.4)  # the recorder has been silent for recorder_timeout_s: going on without it
    assert d.sim_waits(loop, 5.5)[3] is True
    assert by_name(d.judge_sim(d.sim_health(loop, 5.5, 0, None), None, SIM))[
        "sim: backpressure"].level == d.ERROR
