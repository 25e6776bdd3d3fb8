"""`scripts/fleet.sh --algo` (#10 item 2): the learner node runs the trainer's algorithms; a CMARL fleet
trains, flies its MLP actors, records and analyses its bag."""

from __future__ import annotations

import json
import subprocess

import pytest
import torch
from test_fleet_script import EXE, SCRIPT, alive, children, run_to_end

from qmacn_ros.learning.algorithms import ALGORITHMS

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")


@pytest.mark.processes
def test_a_cmarl_fleet_trains_flies_records_and_analyses(tmp_path, reaper):
    """As test_fleet_script's short run, with --algo cmarl: the learner ingests a training episode and the
    agents fly its MLP actors in both episodes (the update itself: test_fleet_learner_loop's cmarl test)."""
    from qmacn_ros.bag.reader import read_bag

    out = tmp_path / "run"
    log = run_to_end(reaper, out, "--algo", "cmarl", "--training", "1", "--inference", "1",
                     "--max-steps", "6", "--move-timeout", "5")
    assert "4 UAVs; cmarl; 1 training + 1 inference episodes" in log
    assert "every step recorded, every episode matches the live metrics" in log
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 2 and summary["steps"] == 12 and summary["newest_policy_version"] >= 1
    assert [e["mode"] for e in summary["per_episode"]] == ["training", "inference"]
    assert "learner (cmarl): 4 actors (mlp-actor:" in (out / "logs" / "learner.log").read_text()
    for m in range(4):
        agent_log = (out / "logs" / f"agent_{m}.log").read_text()
        assert f"agent of UAV {m} (cmarl): mlp-actor:" in agent_log and "dropped" not in agent_log
    contents = read_bag(out / "bag")
    packets = [contents.decode(m) for m in contents.messages if m.msgtype == "qmacn_msgs/msg/ActorParameters"]
    assert packets and all(str(p.architecture).startswith("mlp-actor:") for p in packets)
    assert len([m for m in contents.messages if m.msgtype == "qmacn_msgs/msg/Experience"]) == 6
    ckpt = torch.load(out / "learner.pt", weights_only=True)
    assert ckpt["algo"] == "cmarl" and ckpt["progress"]["experiences"] == 6
    assert not [name for name, pid in children(out).items() if alive(pid)]


@pytest.mark.slow  # fleet.sh up to its policy check (python, torch): ~10 s
def test_an_unknown_algorithm_is_exit_2_naming_the_registrys(tmp_path):
    result = subprocess.run(["bash", str(SCRIPT), "--out", str(tmp_path / "out"), "--algo", "dqn"],
                            capture_output=True, text=True, timeout=240)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "invalid choice: 'dqn'" in result.stderr and all(a in result.stderr for a in ALGORITHMS)
    assert "cannot fly --policy default with --algo dqn" in result.stderr
    assert not (tmp_path / "out" / "pids").read_text()  # nothing was started
