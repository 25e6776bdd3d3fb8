"""`scripts/fleet.sh --policy FILE` (#14 item 9): the agents fly the file's parameters; bad files: exit 2."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
import yaml
from fleet_profile import N_UAVS, ROOT, write_small_profile
from test_fleet_policy_file import flat, fleet_actors, write_run
from test_fleet_script import EXE, launch

from qmacn_ros.env import load_env_config
from qmacn_ros.env.normalize import ObservationNormalizer
from qmacn_ros.interface import parameters, policy_file

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")
SCRIPT = ROOT / "scripts" / "fleet.sh"


@pytest.mark.processes
def test_the_fleet_flies_the_given_policy(tmp_path):
    """Inference only, the fleet seeded 0, the policy's networks built with seed 7: every parameter packet
    in the bag carries the file's values and checksum, every move is v1, and every move's probabilities
    are the file's actor's on that move's recorded observation."""
    from qmacn_ros.bag.reader import read_bag

    small = write_small_profile(tmp_path / "small.yaml")
    data = yaml.safe_load(small.read_text())
    data["training"]["buffer_capacity"] = 1000  # fleet.yaml's learning_starts (180) must fit in it
    small.write_text(yaml.safe_dump(data))
    final, _ = write_run(small, tmp_path / "runs" / "seed7")
    policy = tmp_path / "policy.pt"
    policy_file.export_policy(final, policy)
    expected = fleet_actors(small, 0)
    policy_file.load_into(policy, expected)
    untrained = fleet_actors(small, 0)
    out = tmp_path / "run"
    proc = launch(out, "--profile", str(small), "--training", "0", "--inference", "1", "--max-steps", "3",
                  "--move-timeout", "10", "--policy", str(policy), timeout_s=540)
    log, _ = proc.communicate(timeout=580)
    assert proc.returncode == 0, log
    assert f"policy: the policy file {policy}" in log and f"every episode flew {policy}" in log
    assert json.loads((out / "policy.json").read_text())["source"]["seed"] == 7
    assert "policy_file: policy" in (out / "logs" / "learner.log").read_text()

    contents = read_bag(out / "bag")
    packets = [contents.decode(m) for m in contents.messages if m.msgtype == "qmacn_msgs/msg/ActorParameters"]
    assert sorted(int(p.uav_id) for p in packets) == list(range(N_UAVS))  # v1 only: no training
    for p in packets:
        m = int(p.uav_id)
        assert int(p.version) == 1
        np.testing.assert_array_equal(np.asarray(p.values, dtype=np.float32), flat(expected)[m])
        assert int(p.checksum) == parameters.checksum(flat(expected)[m])
        assert int(p.checksum) != parameters.checksum(flat(untrained)[m])  # not the seed's networks
    normalize = ObservationNormalizer(load_env_config(str(small)))
    observations = {(int(o.episode), int(o.step), int(o.uav_id)): np.asarray(o.values, dtype=np.float64)
                    for o in (contents.decode(m) for m in contents.messages
                              if m.msgtype == "qmacn_msgs/msg/Observation")}
    moves = [contents.decode(m) for m in contents.messages if m.msgtype == "qmacn_msgs/msg/Move"]
    assert len(moves) == 3 * N_UAVS
    for mv in moves:
        m = int(mv.uav_id)
        assert int(mv.policy_version) == 1 and not mv.explored
        x = normalize(observations[(int(mv.episode), int(mv.step), m)])
        probs = expected[m].action_probabilities(x)
        np.testing.assert_allclose(np.asarray(mv.action_probabilities), probs, atol=1e-6)
        assert int(mv.action) == int(np.argmax(probs))
    summary = json.loads((out / "summary.json").read_text())
    assert [e["policy_version"] for e in summary["per_episode"]] == [1]


@pytest.mark.slow  # fleet.sh up to its policy check (python, torch): ~10 s each
@pytest.mark.parametrize("case", ["missing", "corrupt", "wrong_architecture", "trained_without_file"])
def test_a_bad_policy_is_exit_2_naming_it(tmp_path, case, monkeypatch):
    small = write_small_profile(tmp_path / "small.yaml")
    args = ["--profile", str(small)]
    if case == "missing":
        target = tmp_path / "nowhere" / "policy.pt"
    elif case == "corrupt":
        target = tmp_path / "corrupt.pt"
        target.write_bytes(b"\x80\x02 not a policy")
    elif case == "wrong_architecture":  # a small-profile policy on the default profile's fleet
        target, _ = write_run(small, tmp_path / "run")
        args = []
    else:
        if policy_file.shipped_policy() is not None:
            pytest.skip("a shipped policy exists")
        target = "trained"
    result = subprocess.run(["bash", str(SCRIPT), "--out", str(tmp_path / "out"), "--no-record", *args,
                             "--training", "0", "--policy", str(target)],
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 2, result.stdout + result.stderr
    assert str(target) in result.stderr and f"cannot fly --policy {target}" in result.stderr
    assert not (tmp_path / "out" / "pids").read_text()  # nothing was started
