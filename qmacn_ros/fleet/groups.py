"""Which UAVs' agents share a process (fleet.sh --agents-per-process K; docs/fleet.md "Agents per process").

The agent executable hosts the agents of several UAVs, one node each on one executor (``agent --uav-ids
0-3``); fleet.sh splits the fleet into contiguous groups of K UAVs. A group of one is the classic
per-UAV process (``agent_<m>``, ``-p uav_id:=m``), a larger one is named ``agents_<first>-<last>``.
"""

from __future__ import annotations

import math

from qmacn_ros.schema import ConfigError


def default_agents_per_process(n_uavs: int, cores: int) -> int:
    """The K that gives about one agent process per core: ceil(M / cores) (at least 1)."""
    return max(1, math.ceil(n_uavs / max(1, cores)))


def agent_groups(n_uavs: int, per_process: int) -> list[tuple[int, ...]]:
    """UAVs 0..M-1 in contiguous groups of ``per_process`` (the last one may be smaller)."""
    if n_uavs < 1 or per_process < 1:
        raise ConfigError("--agents-per-process", f"needs M >= 1 and K >= 1, got M={n_uavs}, K={per_process}")
    return [tuple(range(a, min(a + per_process, n_uavs))) for a in range(0, n_uavs, per_process)]


def process_name(group: tuple[int, ...]) -> str:
    """``agent_<m>`` for one UAV, ``agents_<first>-<last>`` for a group (its log and pids-file name)."""
    return f"agent_{group[0]}" if len(group) == 1 else f"agents_{group[0]}-{group[-1]}"


def format_uav_ids(group: tuple[int, ...]) -> str:
    """The ``--uav-ids`` text of a group: ``a-b`` for a contiguous run, else comma separated."""
    if len(group) > 1 and list(group) == list(range(group[0], group[-1] + 1)):
        return f"{group[0]}-{group[-1]}"
    return ",".join(map(str, group))


def parse_uav_ids(text: str) -> tuple[int, ...]:
    """``--uav-ids``: comma-separated UAV numbers or ``a-b`` ranges (``0-3``, ``0,2,5-7``), distinct."""
    ids: list[int] = []
    for part in text.split(","):
        first, sep, last = part.strip().partition("-")
        if not first.isdigit() or (sep and not last.isdigit()):
            raise ConfigError("--uav-ids", f"expected numbers or ranges like 0-3,5, got {text!r}")
        lo, hi = int(first), int(last) if sep else int(first)
        if hi < lo:
            raise ConfigError("--uav-ids", f"range {part.strip()!r} runs backwards")
        ids.extend(range(lo, hi + 1))
    if len(set(ids)) != len(ids):
        raise ConfigError("--uav-ids", f"a UAV is named twice in {text!r}")
    return tuple(ids)


def uav_of_host(process: str) -> int:
    """The first UAV of an agent process's name (``agent_3`` -> 3, ``agents_4-7`` -> 4)."""
    return int(process.split("_", 1)[1].split("-", 1)[0])
