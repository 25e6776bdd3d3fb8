"""Checks every message of a recorded bag against the recorder's limits (not a test module itself)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from qmacn_ros.bag.reader import BagContents
from qmacn_ros.fleet.recorded_limits import recorded_limits, recorder_sizes
from qmacn_ros.interface import cdr
from qmacn_ros.interface.scale import load_scaled


def check_bag(contents: BagContents, profile: str | Path, n_uavs: int | None = None
              ) -> tuple[Counter, Counter]:
    """``(checked, refused)``: per topic, the bag's messages checked against the recorder's limits of
    ``profile`` (scaled to ``n_uavs``), and those that fail them with their reason."""
    limits = recorded_limits(recorder_sizes(load_scaled(profile, n_uavs)))
    checked, refused = Counter(), Counter()
    for message in contents.messages:
        limit = limits.get(message.topic)
        if limit is None:
            continue
        checked[message.topic] += 1
        try:
            cdr.check(message.data, limit.layout, limit.limits, limit.max_bytes)
        except cdr.CdrError as exc:
            refused[f"{message.topic}: {exc.reason}"] += 1
    return checked, refused
