"""A rogue participant on the fleet's domain changes nothing: its packets are rejected and counted.

The rogue republishes every genuine actor-parameter packet with altered values, a recomputed CRC-32 and
a much higher version (keeping the learner's signature, or signing with its own key), answers every
observation with a move of its own, injects observations and experiences, and claims for every agent
and for the learner a far newer parameter version in their status messages. With authentication (the
default) the fleet's per-episode results equal those of the same seeded run without the rogue, and
every rogue message is counted by reason; with authentication switched off the same rogue takes the
agents over (the control that shows the test has teeth).
"""

from __future__ import annotations

import pytest
from fleet_helpers import N_UAVS, STEPS, make_agent, make_learner, make_sim
from rogue_participant import ROGUE_VERSION, Replayer, Rogue

from qmacn_ros.fleet import guard, lockstep
from qmacn_ros.fleet.drops import STALE_STEP
from qmacn_ros.fleet.freshness import STALE_STATUS
from qmacn_ros.fleet.key_files import make_keys, new_run

pytestmark = pytest.mark.slow  # in-process fleets, three of them: ~25 s


def run_fleet(ros, profile, rogue: bool, authenticate: bool = True, participant=None, **keys):
    # the pause lets the learner's new parameters reach every agent before the next episode starts
    # (the synchronised episode boundary is issue 12's)
    learner = make_learner(ros, profile, authenticate=authenticate, **keys)
    agents = [make_agent(ros, profile, m, authenticate=authenticate, **keys) for m in range(N_UAVS)]
    bad = Rogue(ros.make_node("rogue"), N_UAVS) if rogue else None
    if participant is not None:
        bad = participant(ros.make_node("replayer"))
    sim = make_sim(ros, profile, episode_pause_s=1.0, authenticate=authenticate, **keys)
    assert ros.spin_until(lambda: sim.finished, timeout_s=90.0), sim.statistics()
    assert sim.exit_code == 0
    return sim, agents, learner, bad


def fresh_fleet(ros):
    """Remove every node: a fresh fleet in the same context."""
    for node in list(ros.nodes):
        ros.executor.remove_node(node)
        ros.nodes.remove(node)
        node.destroy_node()


def test_replayed_genuine_messages_change_nothing_and_are_counted(ros, profile, tmp_path):
    """Issue 26: a keyless participant replays captured genuine messages of this run (episode 0's first
    observations and experiences, earlier moves, version-0 statuses) and of an earlier run on the same
    keys, and forges the recorder's status: the results equal the clean run's, no wait hits its bound,
    and every replay is rejected and counted (stale_step, stale_status, auth_other_run)."""
    keys = tmp_path / "keys"  # its own: the run id changes below
    make_keys(keys, N_UAVS)
    ref, _, ref_learner, recorder = run_fleet(
        ros, profile, rogue=False, participant=lambda node: Replayer(node, N_UAVS, replay=False),
        key_dir=str(keys))
    earlier = recorder.captured
    assert earlier["observation"] and earlier["experience"] and earlier["agent_status"]
    fresh_fleet(ros)
    new_run(keys)  # what scripts/fleet.sh does at every start with --keys reused
    sim, agents, learner, replayer = run_fleet(
        ros, profile, rogue=False, participant=lambda node: Replayer(node, N_UAVS, earlier=earlier),
        key_dir=str(keys))
    expected = [s.__dict__ for s in ref.loop.summaries]
    assert [s.__dict__ for s in sim.loop.summaries] == expected
    assert learner.version == ref_learner.version and learner.experiences == ref_learner.experiences
    stats = sim.statistics()
    assert stats["move_timeouts"] == 0 and stats["sync_timeouts"] == 0 and stats["backpressure_timeouts"] == 0
    sent = replayer.sent
    assert sent["observations"] > 0 and sent["experiences"] > 0 and sent["statuses"] > 0
    assert sent["earlier"] > 0
    assert ros.spin_until(lambda: sum(a.drops[STALE_STEP] for a in agents) >= sent["observations"]
                          and learner.drops[STALE_STEP] >= sent["experiences"], timeout_s=5.0), (
        sent, [a.drops.as_dict() for a in agents], learner.drops.as_dict())
    # the statuses travel KEEP_LAST 1: a replay may overwrite another before delivery; some arrive
    assert sim.drops[STALE_STATUS] > 0, sim.drops.as_dict()
    other_run = guard.Reason.OTHER_RUN
    # the earlier run's moves of the open step: authenticated (auth_other_run) when they reach the sim before
    # the agent's move, refused by their key (duplicate_move) after it (this run's replays are stale)
    sim_earlier = sim.auth.counts().get(other_run, 0) + sim.admission.counts().get(lockstep.DUPLICATE, 0)
    assert sim_earlier > 0 and learner.auth.counts().get(other_run, 0) > 0, (
        sim.auth.counts(), sim.admission.counts())
    assert sum(a.auth.counts().get(other_run, 0) for a in agents) > 0
    # the forged recorder status: unsigned words, rejected (it would have held the sim)
    assert sim.auth.counts().get(guard.Reason.BAD_SIGNATURE, 0) >= 1
    assert sim.loop.recorder is None


def test_rogue_changes_nothing_and_is_counted(ros, profile):
    ref, _, ref_learner, _ = run_fleet(ros, profile, rogue=False)
    fresh_fleet(ros)
    sim, agents, learner, rogue = run_fleet(ros, profile, rogue=True)
    expected = [s.__dict__ for s in ref.loop.summaries]
    assert [s.__dict__ for s in sim.loop.summaries] == expected
    assert len(expected) == 3 and all(e["steps"] == STEPS for e in expected)
    assert ref.statistics()["move_timeouts"] == sim.statistics()["move_timeouts"] == 0
    assert learner.version == ref_learner.version and learner.experiences == ref_learner.experiences
    assert max(a.newest_version for a in agents) < ROGUE_VERSION
    assert rogue.sent["moves"] > 0 and rogue.sent["parameters"] > 0 and rogue.sent["experiences"] > 0

    # every rogue message rejected by authentication, counted by reason (the last ones may still be in flight)
    def total(guard):
        return sum(guard.counts().values())
    # a rogue move that reaches the sim after the agent's is refused by its key before authentication
    # (duplicate_move: nodes/sim_node.py _refused_move), counted in the sim's admission instead
    def screened():
        return sum(sim.admission.counts().values())
    assert set(sim.admission.counts()) <= {lockstep.DUPLICATE, lockstep.STALE_STEP, lockstep.NO_STEP_OPEN}
    # (statuses travel KEEP_LAST: the sim counts each one that reaches it; the learner reads the agents')
    assert ros.spin_until(lambda: total(sim.auth) + screened() >= rogue.sent["moves"] + N_UAVS + 1
                          and total(learner.auth) >= rogue.sent["experiences"], timeout_s=5.0), (
        rogue.sent, sim.auth.counts(), sim.admission.counts(), learner.auth.counts())
    assert total(sim.auth) <= rogue.sent["moves"] + rogue.sent["statuses"]
    assert total(learner.auth) <= rogue.sent["experiences"] + rogue.sent["statuses"]
    # parameter packets travel KEEP_LAST depth M: a burst of the rogue's may overwrite its own older ones
    # before they are delivered, so the agents count at most what it sent (and its observations at once)
    assert rogue.sent["observations"] < sum(total(a.auth) for a in agents) <= (
        rogue.sent["parameters"] + rogue.sent["observations"])
    # moves: unsigned (as the learner statuses), and with the sim's tag of the observation replayed (as
    # the agent statuses, whose 8 signature words are zeros)
    rejected = sim.auth.counts()
    assert set(rejected) == {guard.Reason.MISSING, guard.Reason.BAD_SIGNATURE}
    assert rejected[guard.Reason.MISSING] + screened() >= rogue.sent["moves"] // 2 + 1
    assert rejected[guard.Reason.BAD_SIGNATURE] + screened() >= rogue.sent["moves"] // 2 + N_UAVS
    assert sim.statistics()["auth_rejections"] == rejected
    # the agents: every forged packet for their own UAV and every injected observation
    per_agent = [a.auth.counts() for a in agents]
    bad = guard.Reason.BAD_SIGNATURE
    assert all(set(c) == {bad} and c[bad] >= 2 for c in per_agent)
    assert learner.auth.counts()[guard.Reason.BAD_SIGNATURE] >= rogue.sent["experiences"]


def test_without_authentication_the_rogue_takes_over(ros, profile):
    """The control: the same rogue with authentication switched off explicitly."""
    sim, agents, _, rogue = run_fleet(ros, profile, rogue=True, authenticate=False)
    assert rogue.sent["parameters"] > 0
    assert any(a.newest_version > ROGUE_VERSION for a in agents)  # forged parameters accepted
    assert sim.auth.counts() == {} and not sim.statistics()["authenticated"]
