"""The simulated-time mapping (qmacn_ros/interface/sim_time.py), against values derived by hand."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

from qmacn_ros.env import load_env_config
from qmacn_ros.interface.sim_time import SimTime

ROOT = Path(__file__).resolve().parents[1]


def test_hand_derived_values():
    """T = 4 steps of 10 s: an episode owns 5 slots (states k = 0..4), slot 0 of the run is before it."""
    t = SimTime(steps_per_episode=4, step_ns=10_000_000_000)
    assert t.seconds(0, 0) == 10.0  # slot 1
    assert t.seconds(0, 4) == 50.0  # episode 0's last state, slot 5
    assert t.seconds(1, 0) == 60.0  # slot 6: one step after episode 0's end
    assert t.seconds(2, 3) == 140.0  # (2 * 5 + 3 + 1) * 10
    assert t.stamp(2, 3) == (140, 0)
    quarter = SimTime(steps_per_episode=3, step_ns=250_000_000)  # 0.25 s steps
    assert quarter.stamp(0, 1) == (0, 500_000_000) and quarter.stamp(1, 2) == (1, 750_000_000)  # slots 2, 7


def test_the_shipped_profile_has_10_s_steps_and_180_per_episode():
    t = SimTime.of(load_env_config(str(ROOT / "config" / "default.yaml")))
    assert (t.steps_per_episode, t.step_ns) == (180, 10_000_000_000)
    assert t.seconds(1, 0) == 1820.0 and t.seconds(9999, 180) == 18_100_000.0  # 181 slots per episode


def test_monotonic_across_episode_ends_whatever_they_were():
    """Episodes that end early (batteries, the sim's cut) leave the later episodes' times unchanged."""
    t = SimTime(steps_per_episode=4, step_ns=7)
    lengths = [4, 1, 0, 4, 2]  # moves made before each episode ended
    run = [t.ns(e, k) for e, n in enumerate(lengths) for k in range(n + 1)]
    assert all(a < b for a, b in itertools.pairwise(run))
    assert [t.ns(e, 0) for e in range(5)] == [7 * (5 * e + 1) for e in range(5)]  # not lengths-dependent
    assert [t.episode_step(ns) for ns in run] == [(e, k) for e, n in enumerate(lengths) for k in range(n + 1)]


def test_out_of_range_is_an_error():
    t = SimTime(steps_per_episode=4, step_ns=10)
    for episode, step in ((0, 5), (0, -1), (-1, 0)):
        with pytest.raises(ValueError, match="episode"):
            t.ns(episode, step)
    for ns in (0, 15, -10):  # t = 0 is before the run; 15 is between two states
        with pytest.raises(ValueError, match="multiple"):
            t.episode_step(ns)
    with pytest.raises(ValueError):
        SimTime(0, 10)
