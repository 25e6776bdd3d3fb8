"""What a message must pass before a node spends more than a few microseconds on it (docs/fleet.md
"Bounded cost per message"): the topic's size and shape limits, read from the raw CDR bytes
(:mod:`qmacn_ros.interface.message_limits`), and a token bucket per sender and topic where the middleware
names the sender (rclpy's ``MessageInfo`` ``publisher_gid``). Only what passes is deserialized, then
authenticated. No rclpy here: the nodes pass the bytes, the sender and the clock.

Rejections are counted per reason in the node's drop counter (with its other drops: the sim's summary,
every node's ``/diagnostics``) and in :attr:`Admission.rejected` (the summary's ``admission_rejections``):
``size_limit``, ``shape_limit``, ``cdr_malformed`` (:mod:`qmacn_ros.interface.cdr`) and ``rate_limited``,
and under the receiver's own reasons what its screen refused (the sim: a move the lockstep would drop,
``stale_step``, ``duplicate_move``...; :meth:`Admission.admits`).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass

from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.guard import RateLimitedLog
from qmacn_ros.interface.cdr import SIZE_LIMIT, CdrError, check
from qmacn_ros.interface.message_limits import TopicLimit
from qmacn_ros.schema import bounded

RATE_LIMITED = "rate_limited"  # a sender above its rate on a topic (only where the sender is known)
# a receiver's bounded peek at a raw message: why it would drop it whoever sent it, or None
Screen = Callable[[bytes | memoryview], str | None]


@dataclass(frozen=True)
class RateSettings:
    """The per-sender rate limit (ROS parameters of the sim, the agents and the learner)."""

    sender_rate_hz: float = bounded(
        5000.0, gt=0.0, doc="messages a second one publisher may send on one topic before the excess is "
                            "dropped unread (a genuine sender sends one per step, a few hundred a second)")
    sender_burst: int = bounded(2000, ge=1, doc="messages one publisher may send at once above its rate")


class TokenBucket:
    """``rate`` tokens a second up to ``burst``; :meth:`take` spends one if there is one."""

    def __init__(self, rate: float, burst: int, now: float) -> None:
        self.rate, self.burst = float(rate), float(burst)
        self.tokens, self.at = float(burst), now

    def take(self, now: float) -> bool:
        if now > self.at:
            self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate)
            self.at = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


class SenderRates:
    """One :class:`TokenBucket` per ``(topic, sender)``; at most ``max_senders`` are kept (the least
    recently seen is forgotten first), so senders without end cost bounded memory."""

    def __init__(self, rate: float, burst: int, max_senders: int = 1024) -> None:
        self.rate, self.burst, self.max_senders = float(rate), int(burst), int(max_senders)
        self._buckets: OrderedDict[tuple[str, Hashable], TokenBucket] = OrderedDict()

    def admits(self, topic: str, sender: Hashable, now: float) -> bool:
        key = (topic, sender)
        bucket = self._buckets.get(key)
        if bucket is None:
            bucket = self._buckets[key] = TokenBucket(self.rate, self.burst, now)
            while len(self._buckets) > self.max_senders:
                self._buckets.popitem(last=False)
        else:
            self._buckets.move_to_end(key)
        return bucket.take(now)

    def __len__(self) -> int:
        return len(self._buckets)


class Admission:
    """A node's admission of raw messages: limits per topic, rates per sender, counts per reason."""

    def __init__(self, rates: SenderRates | None, drops: DropCounter | None = None,
                 log: Callable[[str], None] | None = None, clock: Callable[[], float] = time.monotonic
                 ) -> None:
        self.rates, self.clock = rates, clock
        self.drops = drops if drops is not None else DropCounter()
        self.rejected = DropCounter()  # only what admission rejected
        self._log = RateLimitedLog(log, clock=clock)

    def admits(self, topic: str, data: bytes | memoryview, limit: TopicLimit, sender: Hashable | None = None,
               screen: Screen | None = None) -> bool:
        """Whether ``data`` (a raw message on ``topic`` from ``sender``, None when unknown) may be
        deserialized; a rejection is counted and logged at a rate limit.

        The cheapest checks first: the sender's rate, the length, then ``screen`` (the receiver's bounded
        peek: a reason it would drop the message whoever sent it, e.g. a move for a step that is not open),
        then the whole layout."""
        limited = sender is not None and self.rates is not None
        if limited and not self.rates.admits(topic, sender, self.clock()):
            return self.reject(RATE_LIMITED, f"{topic}: sender {sender!r} above its rate")
        if len(data) > limit.max_bytes:
            return self.reject(SIZE_LIMIT, f"{topic}: {len(data)} bytes (at most {limit.max_bytes})")
        reason = screen(data) if screen is not None else None
        if reason is not None:
            return self.reject(reason, f"{topic}: refused by its screen before authentication")
        try:
            check(data, limit.layout, limit.limits, limit.max_bytes)
        except CdrError as exc:
            return self.reject(exc.reason, f"{topic}: {exc}")
        return True

    def reject(self, reason: str, what: str) -> bool:
        """Count and (rate-limited) log one rejection; always False (the caller drops the message)."""
        self.drops.add(reason)
        n = self.rejected.add(reason)
        self._log(f"rejected unread {what} ({n} {reason} so far)")
        return False

    def counts(self) -> dict[str, int]:
        return self.rejected.as_dict()
