"""The fleet's small status messages: who runs which parameter version, how far the recorder has written.

They travel as ``std_msgs/UInt64MultiArray`` (``data`` only; no new interface, so the bag and any ROS
tool read them with the standard types) on transient-local topics (:mod:`qmacn_ros.interface.topics`):

* ``/fleet/learner_status``: ``[boot_id, episodes_through, version]`` -- published by the learner at start
  and after every training episode it ingested (after training and publishing). ``episodes_through`` is
  one more than the number of the last episode whose final (``terminated`` or ``truncated``) experience
  it holds, 0 = none.
* ``/fleet/uav_<m>/policy_status``: ``[boot_id, version]`` -- published by agent m at start (version 0)
  and whenever it swaps in a new parameter version.
* ``/fleet/recorder_status``: ``[boot_id, matched, has_step, episode, step]`` -- published by the
  recorder: ``matched`` = 1 once every per-UAV move subscription has matched a publisher (the sim cannot
  see those matches itself), and ``(episode, step)`` of the last ``UserStates`` it wrote (``has_step``
  = 0 before the first).

``boot_id`` is drawn when the process starts (:func:`new_boot_id`: its start time in microseconds, then
11 random bits): a new value means the process restarted, and a later start has the larger id, so a
receiver takes a status only if it is not behind the last one it took from that sender: a newer boot, or
the same boot with :meth:`progress` not smaller (``qmacn_ros.fleet.freshness.StatusOrder``).
The sim uses them for the episode-boundary synchronisation and the recorder backpressure
(:mod:`qmacn_ros.fleet.sim_loop`, docs/fleet.md "Reproducible runs" and "Lossless recording").
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass

from qmacn_ros.interface.malformed import MalformedError

WRONG_SIZE = "wrong_size"


BOOT_RANDOM_BITS = 11


def new_boot_id() -> int:
    """A 63-bit id of this process's start, ordered by start time: wall-clock microseconds since 1970
    (52 bits, enough until 2112), then 11 random bits (two starts in one microsecond still differ)."""
    micros = time.time_ns() // 1000 % (1 << (63 - BOOT_RANDOM_BITS))
    return (micros << BOOT_RANDOM_BITS) | (int.from_bytes(os.urandom(2), "little") % (1 << BOOT_RANDOM_BITS))


def _ints(data: Sequence[int], n: int, what: str) -> list[int]:
    values = [int(v) for v in data]
    if len(values) != n:
        raise MalformedError(WRONG_SIZE, f"{what} needs {n} values, got {len(values)}")
    return values


@dataclass(frozen=True)
class LearnerStatus:
    boot_id: int
    episodes_through: int  # last episode whose final experience was ingested + 1; 0 = none
    version: int  # the newest parameter version it published

    def encode(self) -> list[int]:
        return [self.boot_id, self.episodes_through, self.version]

    def progress(self) -> tuple[int, ...]:
        """What only grows within one boot (compared in order)."""
        return (self.episodes_through, self.version)

    @classmethod
    def decode(cls, data: Sequence[int]) -> LearnerStatus:
        return cls(*_ints(data, 3, "learner status"))


@dataclass(frozen=True)
class AgentStatus:
    boot_id: int
    version: int  # the parameter version it answers with

    def encode(self) -> list[int]:
        return [self.boot_id, self.version]

    def progress(self) -> tuple[int, ...]:
        return (self.version,)

    @classmethod
    def decode(cls, data: Sequence[int]) -> AgentStatus:
        return cls(*_ints(data, 2, "agent status"))


@dataclass(frozen=True)
class RecorderStatus:
    boot_id: int
    matched: bool
    step: tuple[int, int] | None  # (episode, step) of the last UserStates written

    def encode(self) -> list[int]:
        episode, step = self.step if self.step is not None else (0, 0)
        return [self.boot_id, int(self.matched), int(self.step is not None), episode, step]

    def progress(self) -> tuple[int, ...]:
        """The written step; before the first one, ``matched`` (which only the start waits for: later a
        move publisher that leaves may turn it off again)."""
        episode, step = self.step if self.step is not None else (0, 0)
        written = self.step is not None
        return (int(written), episode, step, 0 if written else int(self.matched))

    @classmethod
    def decode(cls, data: Sequence[int]) -> RecorderStatus:
        boot, matched, has_step, episode, step = _ints(data, 5, "recorder status")
        return cls(boot, bool(matched), (episode, step) if has_step else None)
