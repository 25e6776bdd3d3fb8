"""Effects the fleet's pure control loops share (the nodes carry them out)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Log:
    level: str  # "info" | "warning" | "error"
    text: str
    throttle: bool = False  # at most one per second
