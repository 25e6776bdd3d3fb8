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
from rogue_participant import ROGUE_VERSION, Rogue

from qmacn_ros.fleet import guard

pytestmark = pytest.mark.slow  # in-process fleets, three of them: ~25 s


def run_fleet(ros, profile, rogue: bool, authenticate: bool = True):
    # the pause lets the learner's new parameters reach every agent before the next episode starts
    # (the synchronised episode boundary is issue 12's)
    learner = make_learner(ros, profile, authenticate=authenticate)
    agents = [make_agent(ros, profile, m, authenticate=authenticate) for m in range(N_UAVS)]
    bad = Rogue(ros.make_node("rogue"), N_UAVS) if rogue else None
    sim = make_sim(ros, profile, episode_pause_s=1.0, authenticate=authenticate)
    assert ros.spin_until(lambda: sim.finished, timeout_s=90.0), sim.statistics()
    assert sim.exit_code == 0
    return sim, agents, learner, bad


def test_rogue_changes_nothing_and_is_counted(ros, profile):
    ref, _, ref_learner, _ = run_fleet(ros, profile, rogue=False)
    for node in list(ros.nodes):  # a fresh fleet in the same context
        ros.executor.remove_node(node)
        ros.nodes.remove(node)
        node.destroy_node()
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
    # (statuses travel KEEP_LAST: the sim counts each one that reaches it; the learner reads the agents')
    assert ros.spin_until(lambda: total(sim.auth) >= rogue.sent["moves"] + N_UAVS + 1
                          and total(learner.auth) >= rogue.sent["experiences"], timeout_s=5.0), (
        rogue.sent, sim.auth.counts(), learner.auth.counts())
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
    assert rejected[guard.Reason.MISSING] >= rogue.sent["moves"] // 2 + 1
    assert rejected[guard.Reason.BAD_SIGNATURE] >= rogue.sent["moves"] // 2 + N_UAVS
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
