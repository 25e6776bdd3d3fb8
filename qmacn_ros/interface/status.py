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

``boot_id`` is a random number drawn when the process starts: a new value means the process restarted.
The sim uses them for the episode-boundary synchronisation and the recorder backpressure
(:mod:`qmacn_ros.fleet.sim_loop`, docs/fleet.md "Reproducible runs" and "Lossless recording").
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

from qmacn_ros.interface.malformed import MalformedError

WRONG_SIZE = "wrong_size"


def new_boot_id() -> int:
    """A random 63-bit id of this process's start."""
    return int.from_bytes(os.urandom(8), "little") >> 1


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

    @classmethod
    def decode(cls, data: Sequence[int]) -> LearnerStatus:
        return cls(*_ints(data, 3, "learner status"))


@dataclass(frozen=True)
class AgentStatus:
    boot_id: int
    version: int  # the parameter version it answers with

    def encode(self) -> list[int]:
        return [self.boot_id, self.version]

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

    @classmethod
    def decode(cls, data: Sequence[int]) -> RecorderStatus:
        boot, matched, has_step, episode, step = _ints(data, 5, "recorder status")
        return cls(boot, bool(matched), (episode, step) if has_step else None)
