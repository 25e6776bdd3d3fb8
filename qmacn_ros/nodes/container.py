"""Several nodes of one executable in one process on one executor: the rclpy form of a component
container (docs/fleet.md "Agents per process"). ``agent --uav-ids 0-3`` hosts UAVs 0..3's agents."""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable, Sequence

from rclpy.utilities import remove_ros_args

from qmacn_ros.fleet.groups import parse_uav_ids
from qmacn_ros.nodes.common import FleetNode, main_for_all
from qmacn_ros.schema import ConfigError


def hosted_uav_ids(argv: list[str] | None, prog: str = "agent") -> tuple[int, ...] | None:
    """The UAVs of ``--uav-ids 0-3`` before ``--ros-args`` (None without it: one node, as before); a bad
    list exits 2 naming it (argparse)."""
    extra = remove_ros_args(["node", *(sys.argv[1:] if argv is None else argv)])[1:]
    if not extra:
        return None

    def ids(text: str) -> tuple[int, ...]:
        try:
            return parse_uav_ids(text)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(exc.message) from None

    parser = argparse.ArgumentParser(prog=prog, description="host the agents of several UAVs in one process")
    parser.add_argument("--uav-ids", required=True, type=ids, help="UAVs, e.g. 0-3 or 0,2,5-7")
    return parser.parse_args(extra).uav_ids


def main_hosting(factory: Callable[[int], FleetNode], keys: Sequence[int], argv: list[str] | None) -> int:
    """Run ``factory(k)``'s node for every ``k`` of ``keys`` on one executor (``main_for_all``) until one
    finishes, Ctrl-C or an external shutdown; hosted nodes with one name are refused (exit 2)."""
    return main_for_all([functools.partial(factory, k) for k in keys], argv)
