"""Issue 24 item 4: a fleet run and an offline run with the same seed play the same episodes, so the fleet
flying a policy greedily (`scripts/fleet.sh --training 0`) gives the offline evaluation's per-episode
metrics (experiments.rollout.evaluate on derive_seed(seed, EVAL_EPISODE, i)): a deployment can be
checked against the offline science."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from fleet_profile import write_small_profile
from test_fleet_policy_file import fleet_actors, write_run
from test_fleet_script import EXE, launch

from qmacn_ros.env import load_env_config
from qmacn_ros.env.episode_metrics import EPISODE_COLUMNS
from qmacn_ros.experiments.rollout import evaluate
from qmacn_ros.interface import policy_file
from qmacn_ros.seeding import EVAL_ACTION, EVAL_EPISODE, TRAIN_EPISODE, derive_seed, fleet_episode_seed

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")
SEED, EPISODES = 11, 3


def test_fleet_episodes_are_the_offline_runs() -> None:
    assert [fleet_episode_seed(SEED, e, 2) for e in range(4)] == [
        derive_seed(SEED, TRAIN_EPISODE, 0), derive_seed(SEED, TRAIN_EPISODE, 1),
        derive_seed(SEED, EVAL_EPISODE, 0), derive_seed(SEED, EVAL_EPISODE, 1)]


@pytest.mark.processes
def test_the_fleet_in_inference_gives_the_offline_evaluation(tmp_path):
    small = write_small_profile(tmp_path / "small.yaml")
    data = yaml.safe_load(small.read_text())
    data["training"]["buffer_capacity"] = 1000  # fleet.yaml's learning_starts (180) must fit in it
    small.write_text(yaml.safe_dump(data))
    final, _ = write_run(small, tmp_path / "runs" / "seed7")   # a policy: networks built with seed 7
    actors = fleet_actors(small, 0)
    policy_file.load_into(final, actors)
    env = load_env_config(str(small))
    offline = evaluate(env, actors, [derive_seed(SEED, EVAL_EPISODE, i) for i in range(EPISODES)],
                       derive_seed(SEED, EVAL_ACTION, 1), batch=EPISODES).episodes

    out = tmp_path / "run"
    proc = launch(out, "--profile", str(small), "--training", "0", "--inference", str(EPISODES),
                  "--seed", str(SEED), "--move-timeout", "10", "--policy", str(final), timeout_s=540)
    log, _ = proc.communicate(timeout=580)
    assert proc.returncode == 0, log
    fleet = json.loads((out / "summary.json").read_text())["per_episode"]
    assert [e["episode"] for e in fleet] == list(range(EPISODES))
    assert all(e["move_timeouts"] == 0 for e in fleet)   # every move flew: nothing hovered for a late agent
    for k in EPISODE_COLUMNS:
        np.testing.assert_allclose([e[k] for e in fleet], offline[k], rtol=1e-12, atol=0.0, err_msg=k)
    assert len({round(e["total_reward"], 9) for e in fleet}) == EPISODES   # three different episodes
