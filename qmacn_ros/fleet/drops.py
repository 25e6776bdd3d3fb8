"""Dropped (malformed, stale, unexpected) inputs: counts by reason, and the order of accepted steps.

Why an input is malformed is :class:`qmacn_ros.interface.malformed.MalformedError`'s ``reason``.
"""

from __future__ import annotations

from collections import Counter

STALE_STEP = "stale_step"  # a (boot, episode, step) not newer than the last one accepted: a replay


class DropCounter:
    """Per-reason counts of inputs a node rejected; ``total`` is their sum."""

    def __init__(self) -> None:
        self._counts: Counter[str] = Counter()

    def add(self, reason: str) -> int:
        """Count one drop for ``reason``; returns the new count of that reason."""
        self._counts[reason] += 1
        return self._counts[reason]

    def __getitem__(self, reason: str) -> int:
        return self._counts[reason]

    @property
    def total(self) -> int:
        return sum(self._counts.values())

    def as_dict(self) -> dict[str, int]:
        return dict(sorted(self._counts.items()))


class StepOrder:
    """Accepts one sender's ``(boot_id, episode, step)`` keys only in increasing order: each at most once,
    and a restarted sender (a larger boot id, :func:`qmacn_ros.interface.status.new_boot_id`) may start
    its episodes over (docs/fleet.md "Threat model")."""

    def __init__(self, last: tuple[int, ...] | None = None) -> None:
        self.last = last

    def accepts(self, key: tuple[int, ...]) -> bool:
        """True for a key newer than the last accepted one; the caller then calls :meth:`accept` once it
        has used the input."""
        return self.last is None or key > self.last

    def accept(self, key: tuple[int, ...]) -> None:
        self.last = key
