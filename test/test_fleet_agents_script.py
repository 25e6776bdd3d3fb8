"""`scripts/fleet.sh --uavs M --users N --agents-per-process K` (#27 items 1-2): the nodes load the written
profile, K UAVs' agents share a process (one node each, one executor), and a crash of that process is
restarted with every UAV's agent, each signing with its own key, the bag complete."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import pytest
from test_fleet_script import EXE, SCRIPT, alive, children, launch, sim_episodes, wait_for

from qmacn_ros.interface.profile import SOURCE_PROFILE, env_digest, load_config
from qmacn_ros.interface.scale import load_scaled

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")


def test_bad_scale_and_group_flags_exit_2(tmp_path):
    for args, message in ((["--uavs", "65"], "must be <= 64, got 65 (--uavs)"),
                          (["--users", "x"], "--users must be a whole number"),
                          (["--agents-per-process", "0"], "--agents-per-process must be a whole number")):
        result = subprocess.run(["bash", str(SCRIPT), "--out", str(tmp_path / "out"), *args],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2 and message in result.stderr, result.stderr


@pytest.mark.processes
def test_grouped_agents_crash_restart_and_finish_with_a_complete_bag(tmp_path, reaper):
    out = tmp_path / "run"
    # long enough that the restarted process (a minute to start on the loaded machine) rejoins the run:
    # until it does, each step waits out the 1 s move timeout
    proc = launch(out, "--uavs", "3", "--users", "8", "--agents-per-process", "2", "--training", "30",
                  "--inference", "1", "--max-steps", "6", "--move-timeout", "1", "--respawn-delay", "1",
                  timeout_s=600)
    reaper.append(proc)
    wait_for(lambda: sim_episodes(out) >= 2, proc, 300, "episode 2")
    pid = children(out)["agents_0-1"]
    os.kill(pid, signal.SIGKILL)  # both hosted agents die with their process
    group_log = out / "logs" / "agents_0-1.log"
    wait_for(lambda: group_log.read_text().count("hosting 2 nodes") == 2, proc, 240, "the restarted group")
    log, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, log
    assert "3 UAVs; qmacn" in log and "agents: 2 processes of up to 2 UAVs" in log
    assert sorted(children(out)) == ["agent_2", "agents_0-1", "learner", "recorder", "sim"]
    written = load_config(out / "profile.yaml")  # what every node loaded: the written profile's digest
    assert written == load_scaled(SOURCE_PROFILE, 3, 8)
    assert env_digest(written.env) == env_digest(load_scaled(SOURCE_PROFILE, 3, 8).env)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 31 and summary["steps"] == 31 * 6
    assert summary["restarts_seen"].get("agent_0") == summary["restarts_seen"].get("agent_1") == 1
    assert "agent_2" not in summary["restarts_seen"]  # its own process was not touched
    assert summary["authenticated"] and summary["auth_rejections"] == {}  # each node signs as its UAV
    assert [line.split()[0] for line in (out / "restarts").read_text().splitlines()] == ["agents_0-1"]
    group_log = group_log.read_text()
    assert group_log.count("hosting 2 nodes (/fleet/uav_0/agent, /fleet/uav_1/agent)") == 2
    assert "agent of UAV 0 (qmacn)" in group_log and "agent of UAV 1 (qmacn)" in group_log
    assert "agent of UAV 2 (qmacn)" in (out / "logs" / "agent_2.log").read_text()
    assert "every step recorded, every episode matches the live metrics" in log
    assert not [name for name, p in children(out).items() if alive(p)]
