"""/diagnostics from every node (docs/fleet.md "Diagnostics"): the named fields in one process, a stalled
(SIGSTOPped) agent's status turning WARN/ERROR in a fleet of processes, steady timers on simulated time."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from fleet_helpers import N_UAVS, make_agent, make_learner, make_sim, params
from rclpy.qos import QoSProfile, ReliabilityPolicy

from qmacn_ros.fleet.diagnostics import ERROR, OK, WARN
from qmacn_ros.interface import topics

# what every node's status must carry (the fields), by status name
FIELDS = {
    "sim: lockstep": {"steps/s", "move timeouts", "rejected messages", "step latency mean (ms)"},
    "sim: sync": {"sync waits", "sync timeouts", "waiting (s)"},
    "sim: backpressure": {"backpressure waits", "held (s)", "states ahead of the recorder"},
    **{f"sim: uav_{m} agent": {"consecutive move timeouts", "move timeouts", "policy version"}
       for m in range(N_UAVS)},
    **{f"uav_{m}/agent: policy": {"policy version", "inference latency mean (ms)", "rejected messages"}
       for m in range(N_UAVS)},
    "learner: training": {"updates", "buffer size", "policy version", "rejected messages"},
    "recorder: bag": {"messages written", "messages flushed", "written step", "flushed step",
                      "backlog (messages)"},
}


class Monitor:
    """Subscribes /diagnostics as `ros2 topic echo` would (reliable, volatile) and keeps each status."""

    def __init__(self, node) -> None:
        self.latest: dict[str, object] = {}
        self.arrays: list[DiagnosticArray] = []
        self.levels: dict[str, set[int]] = {}
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name(), self._on,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

    def _on(self, msg: DiagnosticArray) -> None:
        self.arrays.append(msg)
        for s in msg.status:
            self.latest[s.name] = s
            self.levels.setdefault(s.name, set()).add(level(s))

    def has_all(self) -> bool:
        return set(FIELDS) <= set(self.latest)


def level(status) -> int:
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def check_fields(monitor: Monitor) -> None:
    for name, keys in FIELDS.items():
        s = monitor.latest[name]
        assert keys <= set(values(s)), (name, values(s))
        assert s.message and s.hardware_id, name
        assert level(s) in (OK, WARN, ERROR)
    assert monitor.latest["sim: uav_1 agent"].hardware_id == "uav_1"
    assert monitor.latest["uav_2/agent: policy"].hardware_id == "uav_2"


@pytest.mark.slow
def test_every_node_publishes_its_diagnostics_with_the_named_fields(ros, profile, tmp_path):
    from qmacn_ros.nodes.recorder_node import RecorderNode

    monitor = Monitor(ros.make_node("monitor"))
    fast = {"diagnostics_period_s": 0.2}
    recorder = ros.add_node(RecorderNode(context=ros.context, parameter_overrides=params(
        bag_path=str(tmp_path / "bag"), n_uavs=N_UAVS, **fast)))
    learner = make_learner(ros, profile, tmp_path / "learner.pt", **fast)
    for m in range(N_UAVS):
        make_agent(ros, profile, m, **fast)
    sim = make_sim(ros, profile, training_episodes=3, shutdown_when_done=False, **fast)
    assert ros.spin_until(lambda: sim.loop.phase == "done" and learner.learner.updates > 0, timeout_s=90.0)
    ros.spin_until(lambda: False, timeout_s=1.0)  # one more report of every node after the end
    assert monitor.has_all(), sorted(monitor.latest)
    check_fields(monitor)
    done = values(monitor.latest["sim: lockstep"])
    assert done["phase"] == "done" and done["steps"] == str(sim.loop.stats.steps_done)
    assert int(values(monitor.latest["learner: training"])["updates"]) == learner.learner.updates
    assert any(k.startswith("loss ") for k in values(monitor.latest["learner: training"]))
    assert int(values(monitor.latest["uav_0/agent: policy"])["policy version"]) >= 1
    assert int(values(monitor.latest["recorder: bag"])["messages written"]) > 0
    assert all(level(monitor.latest[f"sim: uav_{m} agent"]) == OK for m in range(N_UAVS))
    # the recorder records /diagnostics (a small topic that tells what happened)
    assert recorder.counts.get(topics.DIAGNOSTICS.name(), 0) > 0


def test_diagnostics_run_on_wall_time_while_simulated_time_stands_still(ros, tmp_path):
    """use_sim_time with no /clock: ROS-clock timers stand still, /diagnostics goes on (stamped 0)."""
    from qmacn_ros.nodes.recorder_node import RecorderNode

    monitor = Monitor(ros.make_node("monitor"))
    ros.add_node(RecorderNode(context=ros.context, parameter_overrides=params(
        bag_path=str(tmp_path / "bag"), n_uavs=1, diagnostics_period_s=0.1, use_sim_time=True)))
    assert ros.spin_until(lambda: len(monitor.arrays) >= 3, timeout_s=20.0)
    stamp = monitor.arrays[-1].header.stamp
    assert (stamp.sec, stamp.nanosec) == (0, 0)  # the node's ROS clock: simulated time, none received yet
    assert monitor.latest["recorder: bag"].name == "recorder: bag"


def hosting(pids: dict[str, int], m: int) -> tuple[str, set[int]]:
    """The fleet.sh process (pids file name) that runs UAV m's agent and the UAVs it hosts: ``agent_<m>``,
    or ``agents_<a>-<b>`` with several agents in one process."""
    for name in pids:
        if name.startswith("agent"):
            first, _, last = name.split("_", 1)[1].partition("-")
            uavs = set(range(int(first), int(last or first) + 1))
            if m in uavs:
                return name, uavs
    raise AssertionError(f"no process hosts UAV {m}'s agent: {sorted(pids)}")


def start_fleet(out, domain_id: int) -> subprocess.Popen:
    from test_fleet_script import launch

    return launch(out, "--training", "8", "--inference", "0", "--max-steps", "40", "--move-timeout", "0.3",
                  "--step-period", "0.05", "--domain-id", str(domain_id), "--no-analyze", timeout_s=280)


@pytest.mark.processes
def test_a_stalled_agent_turns_its_uav_status_to_warn_then_error(ros, tmp_path, reaper):
    """SIGSTOP agent 1's process: it cannot report itself, the sim reports "sim: uav_1 agent" WARN, then
    ERROR (3 consecutive move timeouts); SIGCONT: OK again; the run ends normally."""
    from test_fleet_script import EXE, alive, children

    if not EXE.exists():
        pytest.skip("not set up: run scripts/setup.sh")
    monitor = Monitor(ros.make_node("monitor"))
    out = tmp_path / "run"
    proc = start_fleet(out, ros.domain_id)
    reaper.append(proc)

    def spin_until(predicate, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            assert proc.poll() is None, f"the fleet ended before {what}: {proc.communicate()[0]}"
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            ros.executor.spin_once(timeout_sec=0.05)

    def uav_1() -> int:
        s = monitor.latest.get("sim: uav_1 agent")
        return OK if s is None else level(s)

    spin_until(lambda: monitor.has_all() and int(values(monitor.latest["sim: lockstep"])["steps"]) > 0, 180.0,
               "every node's diagnostics while the fleet runs")
    check_fields(monitor)
    assert uav_1() == OK
    name, stalled_uavs = hosting(children(out), 1)
    pid = children(out)[name]
    os.kill(pid, signal.SIGSTOP)
    try:
        spin_until(lambda: uav_1() == ERROR, 90.0, "sim: uav_1 agent ERROR")
        stalled = monitor.latest["sim: uav_1 agent"]
        assert int(values(stalled)["consecutive move timeouts"]) >= 3
        assert "no move in the last" in stalled.message
        for m in set(range(4)) - stalled_uavs:  # the others answer
            assert level(monitor.latest[f"sim: uav_{m} agent"]) == OK, m
        arrays = len(monitor.arrays)
        spin_until(lambda: len(monitor.arrays) > arrays + 3, 30.0, "more reports")
        own = [a for a in monitor.arrays[arrays:] if any(s.name == "uav_1/agent: policy" for s in a.status)]
        assert not own  # a stopped process reports nothing: the sim's view is what tells
    finally:
        os.kill(pid, signal.SIGCONT)
    spin_until(lambda: uav_1() == OK, 60.0, "sim: uav_1 agent OK again")
    log, _ = proc.communicate(timeout=280)
    assert proc.returncode == 0, log
    assert not [name for name, pid in children(out).items() if alive(pid)]
