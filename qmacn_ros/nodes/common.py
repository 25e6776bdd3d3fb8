"""What the fleet's nodes share: validated ROS parameters, the profile, the Jazzy ``main()`` idiom."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from qmacn_ros.configuration import ConfigError, build
from qmacn_ros.fleet.profile import resolve_profile
from qmacn_ros.fleet.settings import EVENTS, SINGLE_THREADED

__all__ = ["EVENTS_POLL_S", "FleetNode", "declare_settings", "main_for", "make_executor", "resolve_profile",
           "spin_until_done"]

# EventsExecutor.spin_once returns at the latest after this; then the loop checks the node's ``done``
# and Python runs pending signal handlers (SIGTERM, SIGINT).
EVENTS_POLL_S = 0.5

T = TypeVar("T")

def declare_settings(node: Node, cls: type[T], section: str) -> T:
    """Declare one ROS parameter per field of ``cls`` and build ``cls`` from their values.

    Parameters are dynamically typed so that ``build`` (not rclpy) judges a value and its error
    names ``<section>.<field>``.
    """
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        descriptor = ParameterDescriptor(dynamic_typing=True, description=f.metadata.get("doc", ""))
        values[f.name] = node.declare_parameter(f.name, f.default, descriptor).value
    return build(cls, values, section)


class FleetNode(Node):
    """A node that can tell the executor it is done (``finished``) with an exit code."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.executor_kind = SINGLE_THREADED  # nodes with NodeSettings take settings.executor
        self.finished = False
        self.exit_code = 0
        self.done = Future()

    def finish(self, exit_code: int = 0) -> None:
        self.finished = True
        self.exit_code = exit_code
        if not self.done.done():
            self.done.set_result(exit_code)

    def close(self) -> None:
        """Called once before the node is destroyed (flush, checkpoint...)."""

    def log_late(self, message: str, error: bool = False) -> None:
        """Log from :meth:`close`: after Ctrl-C the context is already shut down and /rosout is gone."""
        if self.context.ok():
            (self.get_logger().error if error else self.get_logger().info)(message)
        else:
            print(f"[{'ERROR' if error else 'INFO'}] [{self.get_name()}]: {message}", file=sys.stderr)


def make_executor(kind: str, context: rclpy.Context | None = None) -> Executor:
    """The executor named by a node's ``executor`` parameter (docs/fleet.md "Executors")."""
    if kind != EVENTS:
        return SingleThreadedExecutor(context=context)
    try:  # imported here: an older rclpy (a system ROS) may lack it, and single_threaded still works
        from rclpy.experimental import EventsExecutor
    except ImportError as exc:
        raise ConfigError("executor", "'events' needs rclpy.experimental.EventsExecutor, which this rclpy "
                                      "lacks; use -p executor:=single_threaded") from exc
    return EventsExecutor(context=context)


def spin_until_done(executor: Executor, node: FleetNode, kind: str) -> None:
    """Spin ``executor`` (holding ``node``) until the node finishes or the context shuts down.

    The node is added once and never re-added: ``rclpy.spin_once(node, timeout_sec=...)`` re-adds it and
    creates a timeout timer on every call, which costs more than a lockstep step's work. The
    EventsExecutor is driven by ``spin_once`` with a timeout because its ``spin()`` and
    ``spin_until_future_complete()`` busy-loop at 100 % CPU in this rclpy (7.1.6), ignoring SIGTERM.
    """
    if kind == EVENTS:
        while node.context.ok() and not node.done.done():
            executor.spin_once(timeout_sec=EVENTS_POLL_S)
    else:
        executor.spin_until_future_complete(node.done)


def main_for(factory: Callable[[], FleetNode], argv: list[str] | None) -> int:
    """Run ``factory()``'s node until it finishes, Ctrl-C or an external shutdown (Jazzy idiom)."""
    rclpy.init(args=sys.argv if argv is None else ["node", *argv])
    node: FleetNode | None = None
    executor: Executor | None = None
    try:
        node = factory()
        executor = make_executor(node.executor_kind)
        executor.add_node(node)
        node.get_logger().info(f"spinning on the {node.executor_kind} executor")
        spin_until_done(executor, node, node.executor_kind)
        return node.exit_code
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0 if node is None else node.exit_code
    finally:
        if node is not None:
            node.close()
            if executor is not None:
                executor.remove_node(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
