"""scripts/fleet.sh on simulated time (the default): use_sim_time on every node it starts, /clock from the
sim, and every recorded message stamped with t(episode, step); --wall-time switches it off."""

from __future__ import annotations

import subprocess
import time

import pytest
from test_fleet_script import EXE, ROOT, SCRIPT, launch

from qmacn_ros.env import load_env_config
from qmacn_ros.interface.sim_time import SimTime

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")

NODES = {"/sim", "/learner", "/recorder", *(f"/fleet/uav_{m}/agent" for m in range(4))}


def _use_sim_time(ros, fqn: str, timeout_s: float = 120.0) -> bool | None:
    """The ``use_sim_time`` of the running node ``fqn`` (its parameter service); None: no answer."""
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(ros.make_node(f"ask_{abs(hash(fqn))}"), fqn)
    if not client.wait_for_services(timeout_sec=timeout_s):
        return None
    future = client.get_parameters(["use_sim_time"])
    if not ros.spin_until(future.done, timeout_s=timeout_s):
        return None
    return future.result().values[0].bool_value


def _fleet_nodes(ros) -> set[str]:
    node = ros.nodes[0]
    return {f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()}


@pytest.mark.processes
def test_fleet_script_runs_every_node_on_sim_time(ros, tmp_path, reaper):
    from rosgraph_msgs.msg import Clock

    from qmacn_ros.bag.reader import read_bag
    from qmacn_ros.interface import topics
    from qmacn_ros.nodes import qos

    sim_time = SimTime.of(load_env_config(str(ROOT / "config" / "default.yaml")))  # fleet.sh's default
    ticks = []
    ros.make_node("watch").create_subscription(
        Clock, "/clock", lambda m: ticks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        qos.profile(topics.Qos(topics.BEST_EFFORT, topics.VOLATILE, 10_000)))
    out = tmp_path / "run"
    # paced (0.3 s per step): the nodes stay up long enough to be asked for their parameters (a node in
    # the graph answers once it spins: on a loaded machine the learner may take a minute to get there)
    proc = launch(out, "--training", "1", "--inference", "1", "--max-steps", "6", "--move-timeout", "5",
                  "--step-period", "0.3", "--domain-id", str(ros.domain_id), timeout_s=500)
    reaper.append(proc)
    ros.spin_until(lambda: _fleet_nodes(ros) >= NODES or proc.poll() is not None, timeout_s=300.0)
    assert _fleet_nodes(ros) >= NODES, _fleet_nodes(ros)
    answers = {fqn: _use_sim_time(ros, fqn) for fqn in sorted(NODES)}
    assert answers == dict.fromkeys(NODES, True)
    deadline = time.monotonic() + 500
    while proc.poll() is None and time.monotonic() < deadline:
        ros.spin_until(lambda: False, timeout_s=0.2)
    log = proc.communicate(timeout=30)[0]
    assert proc.returncode == 0, log
    assert "time: simulated (use_sim_time, the sim's /clock)" in log

    states = [sim_time.ns(e, k) for e in range(2) for k in range(7)]
    assert ticks and set(ticks) <= set(states) and ticks == sorted(ticks) and len(ticks) >= len(states) // 2
    contents = read_bag(out / "bag")
    stamped = {"qmacn_msgs/msg/Observation", "qmacn_msgs/msg/Move", "qmacn_msgs/msg/UavState",
               "qmacn_msgs/msg/UserStates", "qmacn_msgs/msg/Experience"}
    seen = set()
    for m in contents.messages:
        assert m.timestamp_ns in {0, *states}, m.topic  # the recorder's clock: the sim's /clock (0 before)
        if m.msgtype in stamped:
            seen.add(m.msgtype)
            msg = contents.decode(m)
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            assert stamp == sim_time.ns(msg.episode, msg.step), m.topic
    assert seen == stamped
    assert max(m.timestamp_ns for m in contents.messages) >= states[-2]


def test_wall_time_option_is_in_the_usage():
    result = subprocess.run(["bash", str(SCRIPT), "--help"], capture_output=True, text=True, timeout=30)
    assert result.returncode == 0 and "--wall-time" in result.stdout and "use_sim_time" in result.stdout
