"""The sim's run statistics: what it counts while it runs, its last log line and the summary file."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class RunStats:
    steps_done: int = 0
    latencies: list[float] = field(default_factory=list)
    sync_waits: int = 0
    sync_wait_s: float = 0.0
    sync_timeouts: int = 0
    backpressure_waits: int = 0
    backpressure_wait_s: float = 0.0
    backpressure_timeouts: int = 0
    final_drain_s: float = 0.0  # waited after the last state for the recorder to write it
    restarts_seen: dict[str, int] = field(default_factory=dict)


def done_line(st: dict[str, Any]) -> str:
    """The sim's last log line, from :meth:`SimLoop.statistics` (plus the node's ``dropped_moves``)."""
    return (f"done: {st['episodes']} episodes, {st['steps']} steps, {st['steps_per_s']:.1f} steps/s, "
            f"step latency p50 {st['latency_p50_ms']:.2f} ms p99 {st['latency_p99_ms']:.2f} ms, "
            f"{st['move_timeouts']} move timeouts, {sum(st.get('dropped_moves', {}).values())} dropped "
            "moves, "
            f"sync waits {st['sync_wait_s']:.1f} s ({st['sync_timeouts']} timeouts), backpressure "
            f"{st['backpressure_wait_s']:.1f} s, restarts seen {st['restarts_seen'] or 'none'}")


def report(stats: dict[str, Any], summary_path: str | Path = "") -> str:
    """Write ``stats`` to ``summary_path`` (if given) and return the sim's last log line."""
    if summary_path:
        write_summary(summary_path, stats)
    return done_line(stats)


def write_summary(path: str | Path, stats: dict[str, Any]) -> None:
    """Write the run statistics as JSON, atomically (a reader never sees half a file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(stats, indent=2))
    tmp.replace(path)
