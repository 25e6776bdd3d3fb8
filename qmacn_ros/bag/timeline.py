"""The playback timeline of ``qmacn-play``: recorded messages re-emitted on their original schedule.

Message ``i`` recorded at ``t_i`` is due ``(t_i - t_0) / rate`` seconds after playback starts
(``t_0``: the first selected message).  :class:`Player` sleeps until each message is due and hands
it to a callback; it never catches up by skipping: a late message is sent at once and the lag is
reported in :class:`PlaybackStats`. During playback the bag's own time is ``t_0 + (now - start) rate``
(:meth:`Player.bag_time_ns`): what ``qmacn-play --clock`` publishes on ``/clock``, as ``ros2 bag play
--clock`` does, so sim-time nodes follow a bag recorded on simulated time. The timeline holds anything
with a ``timestamp_ns`` (:class:`Timed`): the recorded messages, and the states ``--standard-views``
rebuilds (:class:`qmacn_ros.bag.views.StateDue`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from qmacn_ros.bag.reader import RawMessage


class Timed(Protocol):
    """An entry of the timeline: due at its bag time ``timestamp_ns``."""

    @property
    def timestamp_ns(self) -> int: ...


def validate_rate(rate: float) -> float:
    """A playback rate must be a finite number > 0."""
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate: must be a finite number > 0, got {rate!r}")
    return float(rate)


def select(messages: Iterable[RawMessage], topics: Sequence[str] | None) -> list[RawMessage]:
    """The messages on ``topics`` (all when None), in timestamp order; an unknown topic is an error."""
    messages = list(messages)
    if topics:
        known = {m.topic for m in messages}
        unknown = sorted(set(topics) - known)
        if unknown:
            raise ValueError(
                f"topics: not in the bag: {', '.join(unknown)} (recorded: {', '.join(sorted(known))})"
            )
        wanted = set(topics)
        messages = [m for m in messages if m.topic in wanted]
    return sorted(messages, key=lambda m: m.timestamp_ns)


def due_offsets(messages: Sequence[Timed], rate: float = 1.0) -> list[float]:
    """Seconds after the start at which each message is due."""
    rate = validate_rate(rate)
    if not messages:
        return []
    t0 = messages[0].timestamp_ns
    return [(m.timestamp_ns - t0) / 1e9 / rate for m in messages]


@dataclass
class PlaybackStats:
    published: int = 0
    max_lag_s: float = 0.0  # latest a message went out after it was due
    stopped_early: bool = False


class Player:
    """Emit messages (any :class:`Timed` entries) on their recorded timeline with an injectable clock."""

    def __init__(
        self,
        messages: Sequence[Timed],
        rate: float = 1.0,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        max_sleep_s: float = 0.05,
    ) -> None:
        self.messages = list(messages)
        self.offsets = due_offsets(self.messages, rate)
        self.rate = validate_rate(rate)
        self.started_at: float | None = None  # the clock's value when :meth:`run` began
        self._clock = clock
        self._sleep = sleep
        self._max_sleep = max_sleep_s

    def bag_time_ns(self, now: float | None = None) -> int | None:
        """The bag's time at clock value ``now`` (default: the clock's now): ``t_0 + (now - start) rate``;
        None before :meth:`run` began or without messages."""
        if self.started_at is None or not self.messages:
            return None
        now = self._clock() if now is None else now
        return self.messages[0].timestamp_ns + round((now - self.started_at) * self.rate * 1e9)

    def run(
        self, emit: Callable[[Any], None], should_stop: Callable[[], bool] = lambda: False
    ) -> PlaybackStats:
        """Emit every entry of ``messages`` when due; ``should_stop`` is polled at least every
        ``max_sleep_s``."""
        stats = PlaybackStats()
        start = self.started_at = self._clock()
        for message, offset in zip(self.messages, self.offsets, strict=True):
            while (wait := start + offset - self._clock()) > 0:
                if should_stop():
                    stats.stopped_early = True
                    return stats
                self._sleep(min(wait, self._max_sleep))
            if should_stop():
                stats.stopped_early = True
                return stats
            stats.max_lag_s = max(stats.max_lag_s, self._clock() - (start + offset))
            emit(message)
            stats.published += 1
        return stats
