"""Shared pytest fixtures. The ROS fixture gives each test its own rclpy Context and executor."""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MPLBACKEND", "Agg")

_domain_counter = itertools.count()


def unique_domain_id() -> int:
    """A ROS domain id for this test, distinct across concurrent test processes and successive tests."""
    base = (os.getpid() * 7) % 90
    return 1 + (base + next(_domain_counter)) % 100


@dataclass
class RosHarness:
    """One isolated ROS world: a Context, a SingleThreadedExecutor on it, and the nodes added to it."""

    context: Any
    executor: Any
    domain_id: int
    nodes: list = field(default_factory=list)

    def add_node(self, node: Any) -> Any:
        """Add ``node`` (built with ``context=self.context``) to the executor; destroyed after the test."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def make_node(self, name: str, **kwargs: Any) -> Any:
        """Create a plain rclpy Node in this context and add it to the executor."""
        from rclpy.node import Node

        return self.add_node(Node(name, context=self.context, **kwargs))

    def spin_until(
        self, predicate: Callable[[], bool], timeout_s: float = 5.0, step_s: float = 0.01
    ) -> bool:
        """Spin the executor until ``predicate()`` is true or ``timeout_s`` passes; return the predicate."""
        import time

        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                return predicate()
            self.executor.spin_once(timeout_sec=step_s)
        return True


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    """Fresh rclpy Context (unique domain id, LOCALHOST discovery) and executor, torn down even on failure."""
    rclpy = pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
    from rclpy.executors import SingleThreadedExecutor

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    domain_id = unique_domain_id()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    executor = SingleThreadedExecutor(context=context)
    harness = RosHarness(context=context, executor=executor, domain_id=domain_id)
    try:
        yield harness
    finally:
        for node in reversed(harness.nodes):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
