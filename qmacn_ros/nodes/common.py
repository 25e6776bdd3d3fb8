"""What the fleet's nodes share: validated ROS parameters, the profile, the Jazzy ``main()`` idiom."""

from __future__ import annotations

import dataclasses
import importlib
import os
import sys
import threading
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.task import Future

from qmacn_ros.fleet.drops import STALE_STEP, DropCounter, StepOrder
from qmacn_ros.fleet.effects import Log
from qmacn_ros.fleet.settings import EVENTS, SINGLE_THREADED
from qmacn_ros.interface.malformed import MalformedError
from qmacn_ros.interface.topics import Topic
from qmacn_ros.nodes import qos
from qmacn_ros.schema import ConfigError, build

__all__ = ["SPIN_POLL_S", "TEARDOWN_LIMIT_S", "FleetNode", "declare_settings", "main_for", "main_for_all",
           "make_executor", "parameter_descriptor", "spin_until_done"]

# spin_once returns at the latest after this; then the loop checks the context and the node's ``done``
# and Python runs pending signal handlers (SIGTERM, SIGINT), so a wake-up lost on shutdown costs 0.5 s.
SPIN_POLL_S = 0.5
# Once the spin ends (finished, signal, shutdown) and the node closed, destroying the node, the executor
# and the context must end within this or the process exits anyway (logged): a DDS participant's
# teardown that hangs must not keep a stopped node alive.
TEARDOWN_LIMIT_S = 5.0

T = TypeVar("T")

INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
FLOAT_MAX = 1.0e300  # "no upper bound" of a FloatingPointRange (rclpy needs finite ends)


def parameter_descriptor(f: dataclasses.Field, hint: Any) -> ParameterDescriptor:
    """The typed, read-only descriptor of one settings field: type, range from its bounds, description.

    Every fleet parameter is read once at start (no node reacts to a change at run time), hence
    ``read_only``. Ranges are inclusive in ROS; a strict bound (``gt``/``lt``) of a float is shown as the
    range's end and enforced by :func:`qmacn_ros.schema.build`, which the description names.
    """
    bounds = dict(f.metadata.get("bounds", {})) if f.metadata else {}
    doc = f.metadata.get("doc", "") if f.metadata else ""
    if bounds:
        sym = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
        doc += f" [{', '.join(f'{sym[k]} {v}' for k, v in bounds.items())}]"
    d = ParameterDescriptor(name=f.name, description=doc.strip(), read_only=True)
    choices = f.metadata.get("choices") if f.metadata else None  # a registry's names (settings.algo)
    if get_origin(hint) is Literal or choices is not None:
        d.type = ParameterType.PARAMETER_STRING
        d.additional_constraints = "one of: " + ", ".join(map(str, choices() if choices else get_args(hint)))
    elif hint is bool:
        d.type = ParameterType.PARAMETER_BOOL
    elif hint is int:
        d.type = ParameterType.PARAMETER_INTEGER
        if bounds:
            lo = bounds["ge"] if "ge" in bounds else (int(bounds["gt"]) + 1 if "gt" in bounds else INT64_MIN)
            hi = bounds["le"] if "le" in bounds else (int(bounds["lt"]) - 1 if "lt" in bounds else INT64_MAX)
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    elif hint is float:
        d.type = ParameterType.PARAMETER_DOUBLE
        if bounds:
            lo = bounds.get("ge", bounds.get("gt", -FLOAT_MAX))
            hi = bounds.get("le", bounds.get("lt", FLOAT_MAX))
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    else:
        d.type = ParameterType.PARAMETER_STRING
    return d


def declare_settings(node: Node, cls: type[T], section: str) -> T:
    """Declare one typed ROS parameter per field of ``cls`` and build ``cls`` from their values.

    A value rclpy rejects (wrong type, out of range) is judged by ``build`` instead, whose error names
    ``<section>.<field>``; an integer given for a float parameter is accepted, as ``build`` does.
    """
    hints = get_type_hints(cls)
    values: dict[str, Any] = {}
    rejected: list[tuple[dataclasses.Field, ParameterDescriptor, Any]] = []
    for f in dataclasses.fields(cls):
        descriptor = parameter_descriptor(f, hints[f.name])
        try:
            values[f.name] = node.declare_parameter(f.name, f.default, descriptor).value
        except (InvalidParameterTypeException, InvalidParameterValueException):
            override = node._parameter_overrides.get(f.name)  # what rclpy refused (no public accessor)
            values[f.name] = override.value if override is not None else f.default
            rejected.append((f, descriptor, values[f.name]))
    settings = build(cls, values, section)
    for f, descriptor, value in rejected:  # valid after all (an int for a float): declare it as a float
        node.declare_parameter(f.name, getattr(settings, f.name) * 1.0 if descriptor.type ==
                               ParameterType.PARAMETER_DOUBLE else value, descriptor, ignore_override=True)
    return settings


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Name`` (imported from ``pkg.msg``)."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class FleetNode(Node):
    """A node that can tell the executor it is done (``finished``) with an exit code.

    It also holds the node's :class:`DropCounter` and the one way to drop an input (:meth:`drop`) and to
    drop an out-of-order one (:meth:`stale`), and carries out the effects of a pure loop (qmacn_ros/fleet)
    by their ``handlers`` (:meth:`carry_out`).
    """

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.executor_kind = SINGLE_THREADED  # nodes with NodeSettings take settings.executor
        self.finished = False
        self.exit_code = 0
        self.done = Future()
        self.drops = DropCounter()
        self.handlers: dict[type, Callable[[Any], object]] = {Log: self.log}  # effect type -> handler

    def carry_out(self, effects: Iterable[Any]) -> None:
        """Carry out a loop's effects in order, each by the handler of its type."""
        for effect in effects:
            self.handlers[type(effect)](effect)

    def drop(self, reason: str, what: str, why: Exception | None = None) -> None:
        """Count a rejected input under ``reason``; log it, and ``why`` if given, at most once a second."""
        n = self.drops.add(reason)
        self.get_logger().warning(f"dropped {what}: {why or reason} ({n} so far)", throttle_duration_sec=1.0)

    def publisher(self, row: Topic, uav_id: int | None = None, n_uavs: int = 0) -> Any:
        """A publisher of the table's ``row`` (qmacn_ros/interface/topics.py): its type, name and QoS."""
        return self.create_publisher(message_class(row.msgtype), row.name(uav_id),
                                     qos.profile(row.qos(n_uavs)))

    def subscribe(self, row: Topic, callback: Callable, uav_id: int | None = None, n_uavs: int = 0,
                  reader: bool = True) -> Any:
        """A subscription of the table's ``row`` with its QoS; ``reader``: with the deep history of a reader
        of authenticated messages (:meth:`qmacn_ros.interface.topics.Qos.reader`)."""
        offered = row.qos(n_uavs)
        return self.create_subscription(message_class(row.msgtype), row.name(uav_id), callback,
                                        qos.profile(offered.reader(row.reader_depth) if reader else offered))

    def parsed(self, what: str, parse: Callable[[], T]) -> T | None:
        """``parse()``, or None once the MalformedError it raised is dropped as ``what`` (counted, logged)."""
        try:
            return parse()
        except MalformedError as exc:
            self.drop(exc.reason, what, exc)
            return None

    def stale(self, order: StepOrder, key: tuple[int, int], what: str) -> bool:
        """True (dropped as ``stale_step``) when ``key`` is not newer than the last accepted one."""
        if order.accepts(key):
            return False
        self.drop(STALE_STEP, f"{what} {key} (last {order.last})")
        return True

    def log(self, entry: Any) -> None:
        """Log a loop's :class:`qmacn_ros.fleet.effects.Log` (rclpy wants one call site per severity)."""
        logger = self.get_logger()
        if entry.level == "error":
            logger.error(entry.text)
        elif entry.level == "warning" and entry.throttle:
            logger.warning(entry.text, throttle_duration_sec=1.0)
        elif entry.level == "warning":
            logger.warning(entry.text)
        else:
            logger.info(entry.text)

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


RCLError = rclpy_implementation.RCLError  # what rclpy raises when a call meets a context shut down


def spin_until_done(executor: Executor, *nodes: FleetNode) -> None:
    """Spin ``executor`` (holding ``nodes``) until one of them finishes or the context shuts down.

    The nodes are added once and never re-added: ``rclpy.spin_once(node, timeout_sec=...)`` re-adds one and
    creates a timeout timer on every call, which costs more than a lockstep step's work. The
    EventsExecutor is driven by ``spin_once`` with a timeout because its ``spin()`` and
    ``spin_until_future_complete()`` busy-loop at 100 % CPU in this rclpy (7.1.6), ignoring SIGTERM; the
    single-threaded one the same way, so that the context is re-checked at least every ``SPIN_POLL_S``.
    """
    while nodes[0].context.ok() and not any(node.done.done() for node in nodes):
        try:
            executor.spin_once(timeout_sec=SPIN_POLL_S)
        except RCLError:  # the context shut down (Ctrl-C, SIGTERM) between the check and the wait
            if nodes[0].context.ok():
                raise
            return


def exit_if_teardown_hangs(exit_code: Callable[[], int],
                           limit_s: float = TEARDOWN_LIMIT_S) -> threading.Timer:
    """A daemon timer that ends the process with ``exit_code()`` if teardown takes over ``limit_s``."""
    def give_up() -> None:
        code = exit_code()
        print(f"[WARN] teardown did not end within {limit_s:g} s: exiting with status {code}",
              file=sys.stderr, flush=True)
        os._exit(code)

    timer = threading.Timer(limit_s, give_up)
    timer.daemon = True
    timer.start()
    return timer


def main_for(factory: Callable[[], FleetNode], argv: list[str] | None) -> int:
    """Run ``factory()``'s node until it finishes, Ctrl-C or an external shutdown (Jazzy idiom)."""
    return main_for_all([factory], argv)


def exit_code_of(nodes: Sequence[FleetNode]) -> int:
    """A process's status: the first non-zero exit code of its nodes, else 0."""
    return next((n.exit_code for n in nodes if n.exit_code), 0)


def main_for_all(factories: Sequence[Callable[[], FleetNode]], argv: list[str] | None) -> int:
    """Run the node of every factory in this process on one executor (the nodes/container.py case; one
    node: ``main_for``) until one finishes, Ctrl-C or an external shutdown; then close and destroy each."""
    rclpy.init(args=sys.argv if argv is None else ["node", *argv])
    nodes: list[FleetNode] = []
    executor: Executor | None = None
    try:
        nodes.extend(factory() for factory in factories)
        names = [n.get_fully_qualified_name() for n in nodes]
        if len(set(names)) != len(names):  # a global -r __ns:= puts every hosted node in one namespace
            raise ConfigError("__ns", f"the nodes of one process share the name {names[0]}: drop -r __ns:=")
        kind = nodes[0].executor_kind
        executor = make_executor(kind)
        for node in nodes:
            executor.add_node(node)
        nodes[0].get_logger().info(f"spinning on the {kind} executor" if len(nodes) == 1 else
                                   f"hosting {len(nodes)} nodes ({', '.join(names)}) on one {kind} executor")
        spin_until_done(executor, *nodes)
        return exit_code_of(nodes)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return exit_code_of(nodes)
    finally:
        for node in nodes:
            node.close()  # the node's own flush (a checkpoint, the bag) is not timed
        watchdog = exit_if_teardown_hangs(lambda: exit_code_of(nodes))
        for node in nodes:
            if executor is not None:
                executor.remove_node(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
        watchdog.cancel()
