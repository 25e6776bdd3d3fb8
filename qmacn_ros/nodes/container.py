"""Several nodes of one executable in one process on one executor: the rclpy form of a component
container (docs/fleet.md "Agents per process"). ``agent --uav-ids 0-3`` hosts UAVs 0..3's agents."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.utilities import remove_ros_args

from qmacn_ros.fleet.groups import parse_uav_ids
from qmacn_ros.nodes.common import SPIN_POLL_S, FleetNode, exit_if_teardown_hangs, make_executor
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


def exit_code_of(nodes: Sequence[FleetNode]) -> int:
    """The process's status: the first non-zero exit code of its nodes, else 0."""
    return next((n.exit_code for n in nodes if n.exit_code), 0)


def spin_until_any_done(executor: Executor, nodes: Sequence[FleetNode]) -> None:
    """Spin ``executor`` until one of ``nodes`` finishes or the context shuts down (as spin_until_done)."""
    while nodes[0].context.ok() and not any(n.done.done() for n in nodes):
        executor.spin_once(timeout_sec=SPIN_POLL_S)


def main_hosting(factory: Callable[[int], FleetNode], keys: Sequence[int], argv: list[str] | None) -> int:
    """Run ``factory(k)``'s node for every ``k`` of ``keys`` on one executor until one finishes, Ctrl-C or
    an external shutdown; each node is closed and destroyed, as ``main_for`` does for one."""
    rclpy.init(args=sys.argv if argv is None else ["node", *argv])
    nodes: list[FleetNode] = []
    executor: Executor | None = None
    try:
        for k in keys:
            nodes.append(factory(k))
        names = [n.get_fully_qualified_name() for n in nodes]
        if len(set(names)) != len(names):  # a global -r __ns:= would put them all in one namespace
            raise ConfigError("--uav-ids", f"the hosted nodes share a name ({names[0]}): drop -r __ns:=")
        executor = make_executor(nodes[0].executor_kind)
        for node in nodes:
            executor.add_node(node)
        nodes[0].get_logger().info(f"hosting {len(nodes)} nodes ({', '.join(names)}) on one "
                                   f"{nodes[0].executor_kind} executor")
        spin_until_any_done(executor, nodes)
        return exit_code_of(nodes)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return exit_code_of(nodes)
    finally:
        for node in nodes:
            node.close()
        watchdog = exit_if_teardown_hangs(lambda: exit_code_of(nodes))
        for node in nodes:
            if executor is not None:
                executor.remove_node(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
        watchdog.cancel()
