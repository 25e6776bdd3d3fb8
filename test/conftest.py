"""Shared pytest fixtures and markers.

* ``ros``: each test its own rclpy Context and executor.
* ``profile``: the small fast profile (test/fleet_profile.py), one file per test module.
* ``reaper``: kills the process groups a failed test left behind.
* the markers (pytest.ini): ``processes``, ``root``, ``slow``; ``scripts/test.sh --fast`` leaves out all
  three. A ``root`` test is skipped here without root and iproute2.
"""

from __future__ import annotations

import itertools
import os
import shutil
import signal
import subprocess
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MPLBACKEND", "Agg")

_domain_counter = itertools.count()


def unique_domain_id() -> int:
    """A ROS domain id for this test, distinct across concurrent test processes and successive tests."""
    shard, shards = int(os.environ.get("QMACN_TEST_SHARD", 0)), int(os.environ.get("QMACN_TEST_SHARDS", 1))
    if shards > 1:  # scripts/test.sh --fast: each shard its own band of ids, so shards never share one
        band = 100 // shards
        return 1 + shard * band + next(_domain_counter) % band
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


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Skip the ``root`` tests where network namespaces cannot be made."""
    if os.geteuid() == 0 and shutil.which("ip") is not None:
        return
    skip = pytest.mark.skip(reason="network namespaces need root and iproute2")
    for item in items:
        if item.get_closest_marker("root") is not None:
            item.add_marker(skip)


@pytest.fixture(scope="module")
def profile(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The small fast profile (4 UAVs, short episodes; test/fleet_profile.py), written once per module."""
    from fleet_profile import write_small_profile

    return write_small_profile(tmp_path_factory.mktemp("profile") / "small.yaml")


@pytest.fixture
def reaper() -> Iterator[list[subprocess.Popen]]:
    """Kill whatever a failed test left behind (the assertions check that nothing was): append each
    ``Popen`` started with ``start_new_session=True``; its process group is killed after the test."""
    procs: list[subprocess.Popen] = []
    yield procs
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
