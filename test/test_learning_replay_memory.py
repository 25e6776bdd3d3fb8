"""The replay buffer's memory (learning/replay_memory.py): its size from the profile, and the refusal of a
buffer that could never fill the machine's memory (or a given cap), when it is made."""

from __future__ import annotations

import numpy as np
import pytest

from qmacn_ros.learning.replay import ReplayBuffer, RunReplay
from qmacn_ros.learning.replay_memory import (
    GIB,
    available_bytes,
    buffer_bytes,
    capacity_for_run,
    transition_bytes,
)
from qmacn_ros.schema import ConfigError


def test_the_size_is_what_the_arrays_take_once_full():
    buf = RunReplay(3, 7, 11, 4, 5)
    arrays = sum(a.nbytes for a in buf.data.values())
    assert buf.nbytes == arrays == buffer_bytes(7, 11, 4, 5, runs=3)
    # by hand: 2 x 11 float32 states, 2 x 4 x 5 float32 observations, 4 int64 actions, a float32, a bool
    assert transition_bytes(11, 4, 5) == 88 + 160 + 32 + 4 + 1


def test_the_issues_64_uav_buffer_is_refused_before_it_fills():
    # M = 64, N = 400: state 2 M N = 51 200 numbers, an observation 3 + M = 67
    each = transition_bytes(51_200, 64, 67)
    assert each == 2 * 51_200 * 4 + 2 * 64 * 67 * 4 + 64 * 8 + 5 == 444_421
    assert buffer_bytes(50_000, 51_200, 64, 67) / 1e9 == pytest.approx(22.2, abs=0.05)  # the issue's ~20 GB
    with pytest.raises(ConfigError, match=r"training\.buffer_capacity: .*20\.69 GiB, more than the given "
                                          r"limit, 4\.00 GiB: lower buffer_capacity \(at most 9664\)"):
        RunReplay(1, 50_000, 51_200, 64, 67, memory_limit_bytes=4 * GIB)
    fits = RunReplay(1, 9664, 51_200, 64, 67, memory_limit_bytes=4 * GIB)  # no page taken yet
    assert fits.nbytes <= 4 * GIB and np.all(fits.size == 0)


def test_available_memory_from_meminfo(tmp_path):
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:       24000000 kB\nMemFree:  100 kB\nMemAvailable:   2048 kB\n")
    assert available_bytes(meminfo) == 2048 * 1024
    meminfo.write_text("MemTotal: 1 kB\n")
    assert available_bytes(meminfo) is None and available_bytes(tmp_path / "absent") is None
    here = available_bytes()
    if here is not None:  # this machine: a buffer of twice its available memory is refused by default
        with pytest.raises(ConfigError, match=r"more than the memory available \(MemAvailable\)"):
            ReplayBuffer(2 * here // transition_bytes(1000, 4, 7) + 1, 1000, 4, 7)


def test_a_run_holds_no_more_transitions_than_it_trains_on():
    assert capacity_for_run(50_000, 3, 180) == 540  # fleet.sh's default: 3 training episodes
    assert capacity_for_run(50_000, 1000, 180) == 50_000  # the profile's |D| caps a long run
    assert capacity_for_run(50_000, 0, 180) == 1  # an inference-only fleet: no full-size buffer
    assert capacity_for_run(50_000, -1, 180) == 50_000  # unknown: the profile's
    # the issue's 64-UAV inference fleet: the buffer that was refused (20.69 GiB) is now one transition
    assert buffer_bytes(capacity_for_run(50_000, 0, 180), 51_200, 64, 67) == transition_bytes(51_200, 64, 67)
