"""The nodes' executor choice (``executor`` parameter): both executors idle quietly and stop on signals.

The EventsExecutor's own ``spin()`` busy-loops at 100 % CPU in this rclpy and ignores SIGTERM
(docs/fleet.md "Executors"); ``nodes.common.spin_until_done`` drives it with ``spin_once`` instead.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from qmacn_ros.fleet.settings import AgentSettings, LearnerSettings, SimSettings
from qmacn_ros.schema import ConfigError, build

ROOT = Path(__file__).resolve().parents[1]
EXE = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros"
needs_install = pytest.mark.skipif(not (EXE / "agent").exists(), reason="not set up: run scripts/setup.sh")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class SpinnerClock:
    """A busy loop started beside a process under test (same niceness): its CPU time is the CPU a process
    at that niceness could have had, the wall time on an idle machine and far less on a loaded one.

    Windows and deadlines measured on it mean the same on any machine load, where a wall-clock window
    lets a busy loop pass under load (it gets a small share of a core) and a slow idle node fail.
    """

    def __enter__(self) -> SpinnerClock:
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        self.zero = cpu_seconds(self.proc.pid)
        return self

    def __call__(self) -> float:
        return cpu_seconds(self.proc.pid) - self.zero

    def sleep(self, seconds: float) -> None:
        """Return once ``seconds`` pass on this clock."""
        end = self() + seconds
        self.wait_for(lambda: self() >= end, 2 * seconds, f"{seconds} s")

    def wait_for(self, condition, seconds: float, what: str, wall_limit_s: float = 600.0) -> None:
        """Return once ``condition()`` holds; fail if ``seconds`` pass on this clock first."""
        end, wall_end = self() + seconds, time.monotonic() + wall_limit_s
        while not condition():
            assert self() < end, f"{what} took over {seconds} s of a busy loop's CPU time"
            assert time.monotonic() < wall_end, f"{what}: the busy loop starved for {wall_limit_s} s"
            time.sleep(0.05)

    def __exit__(self, *exc) -> None:
        self.proc.kill()
        self.proc.wait()


def start_agent(executor: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(190, 230)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    params = ["--ros-args", "--params-file", str(ROOT / "config" / "fleet.yaml"), "-p", "authenticate:=false"]
    return subprocess.Popen([str(EXE / "agent"), *params, "-p", "uav_id:=0", "-p", f"executor:={executor}"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_until_spinning(proc: subprocess.Popen) -> str:
    """Read the agent's output until it says which executor it spins on (then it waits for observations)."""
    for line in proc.stdout:
        if "spinning on the" in line:
            return line
    pytest.fail(f"the agent exited before it was up (code {proc.wait()})")


def test_executor_parameter_is_validated_with_its_name():
    for cls, section in ((SimSettings, "sim"), (AgentSettings, "agent"), (LearnerSettings, "learner")):
        assert build(cls, {"uav_id": 0} if cls is AgentSettings else {}, section).executor == "events"
        message = rf"{section}\.executor: must be one of \['events', 'single_threaded'\]"
        with pytest.raises(ConfigError, match=message):
            build(cls, {"executor": "multi"}, section)


def test_make_executor_builds_the_named_executor():
    rclpy = pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh")
    from rclpy.executors import SingleThreadedExecutor

    from qmacn_ros.nodes.common import make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=random.randint(190, 230))
    try:
        events = make_executor("events", context)
        assert type(events).__name__ == "EventsExecutor"
        threaded = make_executor("single_threaded", context)
        assert isinstance(threaded, SingleThreadedExecutor)
        threaded.shutdown()
        events.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_events_without_rclpy_experimental_is_a_clear_config_error(monkeypatch):
    pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh")
    import sys

    from qmacn_ros.nodes.common import make_executor

    monkeypatch.setitem(sys.modules, "rclpy.experimental", None)  # as an rclpy without it
    with pytest.raises(ConfigError, match=r"executor: 'events' needs rclpy.experimental.EventsExecutor"):
        make_executor("events")


@pytest.mark.processes
@needs_install
@pytest.mark.parametrize("executor", ["events", "single_threaded"])
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT])
def test_an_idle_node_does_not_spin_the_cpu_and_stops_on_a_signal(executor, stop):
    proc = start_agent(executor)
    try:
        assert f"spinning on the {executor} executor" in wait_until_spinning(proc)
        assert_idle_then_stops(proc, stop)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def assert_idle_then_stops(proc: subprocess.Popen, stop: int) -> None:
    """``proc`` uses far less CPU than a busy loop for 2 s, then ends with status 0 on ``stop``."""
    with SpinnerClock() as clock:
        before, start = cpu_seconds(proc.pid), clock()
        clock.sleep(2.0)
        busy = (cpu_seconds(proc.pid) - before) / (clock() - start)
        assert busy < 0.5, f"an idle agent used {busy:.0%} of what a busy loop got"  # a busy loop: ~100 %
        proc.send_signal(stop)
        clock.wait_for(lambda: proc.poll() is not None, 10.0, "stopping on the signal")
    assert proc.returncode == 0, proc.stdout.read()


@pytest.mark.processes
@needs_install
def test_a_bad_executor_value_is_a_configuration_error():
    proc = start_agent("multi")
    out, _ = proc.communicate(timeout=60.0)
    assert proc.returncode == 2
    assert "agent.executor: must be one of ['events', 'single_threaded']" in out


def test_a_hung_teardown_ends_the_process_with_the_nodes_exit_code():
    pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh")
    hung = ("import time\nfrom qmacn_ros.nodes.common import exit_if_teardown_hangs\n"
            "exit_if_teardown_hangs(lambda: 3, limit_s=0.2)\ntime.sleep(60)\n")
    proc = subprocess.run([sys.executable, "-c", hung], capture_output=True, text=True, timeout=50)
    assert proc.returncode == 3
    assert "teardown did not end within 0.2 s: exiting with status 3" in proc.stderr
    ended = ("from qmacn_ros.nodes.common import exit_if_teardown_hangs\n"
             "exit_if_teardown_hangs(lambda: 3, limit_s=30).cancel()\n")
    proc = subprocess.run([sys.executable, "-c", ended], capture_output=True, text=True, timeout=50)
    assert proc.returncode == 0 and "teardown" not in proc.stderr  # cancelled: the normal exit stands


@pytest.mark.processes
@needs_install
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT])
def test_hosted_agents_share_one_executor_and_stop_on_a_signal(stop):
    """``agent --uav-ids 0-1`` (#27 item 2): two nodes in their namespaces on one executor, idle quietly,
    stop with status 0; a global namespace remap would give them one name: refused, exit 2."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(190, 230)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    params = ["--ros-args", "--params-file", str(ROOT / "config" / "fleet.yaml"), "-p", "authenticate:=false"]
    proc = subprocess.Popen([str(EXE / "agent"), "--uav-ids", "0-1", *params], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = next((x for x in proc.stdout if "hosting" in x), "")
        assert "hosting 2 nodes (/fleet/uav_0/agent, /fleet/uav_1/agent) on one events executor" in line
        assert_idle_then_stops(proc, stop)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    same = subprocess.run([str(EXE / "agent"), "--uav-ids", "0,1", *params, "-r", "__ns:=/fleet/uav_0"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert same.returncode == 2 and "share the name /fleet/uav_0/agent: drop -r __ns:=" in same.stderr
    bad = subprocess.run([str(EXE / "agent"), "--uav-ids", "1-0", *params], env=env, capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and "range '1-0' runs backwards" in bad.stderr
