"""`scripts/fleet.sh --shots S` (#28 item 2): the agents sample their quantum actors like a QPU."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
import yaml
from fleet_profile import N_UAVS, ROOT, write_small_profile
from test_fleet_script import EXE, launch

SCRIPT = ROOT / "scripts" / "fleet.sh"


@pytest.mark.parametrize(("args", "message"), [
    (["--shots", "many"], "--shots must be a whole number of shots (0: exact), got 'many'"),
    (["--shots", "-3"], "--shots must be a whole number"),
])
def test_bad_shots_are_a_clear_error(args, message):
    result = subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2 and message in result.stderr


@pytest.mark.processes
@pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")
def test_the_fleet_flies_with_shots(tmp_path):
    """Every move's probabilities come from shot estimates: log-probability differences over beta_a are
    multiples of 2 / S (exact expectations would almost never be); the agents say so in their logs."""
    from qmacn_ros.bag.reader import read_bag

    shots = 32
    small = write_small_profile(tmp_path / "small.yaml")
    data = yaml.safe_load(small.read_text())
    data["training"]["buffer_capacity"] = 1000  # fleet.yaml's learning_starts (180) must fit in it
    small.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    proc = launch(out, "--profile", str(small), "--training", "0", "--inference", "1", "--max-steps", "3",
                  "--move-timeout", "10", "--policy", "untrained", "--shots", str(shots), timeout_s=540)
    log, _ = proc.communicate(timeout=580)
    assert proc.returncode == 0, log
    assert f"from {shots} shots per decision" in log
    for m in range(N_UAVS):
        assert f"{shots} shots per decision" in (out / "logs" / f"agent_{m}.log").read_text()
    contents = read_bag(out / "bag")
    moves = [contents.decode(x) for x in contents.messages if x.msgtype == "qmacn_msgs/msg/Move"]
    assert len(moves) == 3 * N_UAVS
    beta = data["actor"]["beta"]
    for mv in moves:
        p = np.asarray(mv.action_probabilities, dtype=np.float64)
        steps = (np.log(p) - np.log(p[0])) / beta * shots / 2
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-3)
