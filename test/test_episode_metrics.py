"""One episode-metrics accumulator; the same columns in metrics.csv, summary.json and episodes.csv."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from bag_synthetic import TOPIC_METRICS, TOPIC_USERS, synthetic_run, write_run
from fleet_profile import N_UAVS, STEPS, write_small_profile

from qmacn_ros.bag.analyze import main as analyze
from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.env.episode_metrics import (
    EPISODE_COLUMNS,
    OLD_COLUMN_NAMES,
    EpisodeAccumulator,
    EpisodeRecord,
    StepMetrics,
    current_names,
)
from qmacn_ros.experiments.aggregate import read_metrics
from qmacn_ros.experiments.rollout import Evaluation, run_episodes
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import CSV_COLUMNS, train
from qmacn_ros.fleet.peers import Peers
from qmacn_ros.fleet.settings import SimSettings
from qmacn_ros.fleet.sim_loop import DONE, SimLoop
from qmacn_ros.fleet.sim_summary import write_summary
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.schema import build, load_section
from qmacn_ros.seeding import fleet_episode_seed

SEED = 3
ACTIONS = np.array([[1, 2, 3], [3, 0, 4], [2, 2, 1], [0, 1, 3]])  # step t of every episode: ACTIONS[t]


def one_step(reward, support, qos, overlap, used, residual) -> StepMetrics:
    """A StepMetrics of one episode (batch of 1)."""
    return StepMetrics(*(np.array([v], dtype=np.float64) for v in (reward, support, qos, overlap)),
                       np.asarray([used], dtype=np.float64), np.asarray([residual], dtype=np.float64))


def test_episode_accumulator_by_hand():
    acc = EpisodeAccumulator(1, n_uavs=2)
    acc.add(one_step(1.0, 0.5, 10.0, 0.2, [100.0, 50.0], [900.0, 950.0]), timeouts=1, policy_version=3)
    acc.add(one_step(2.0, 1.0, 20.0, 0.4, [100.0, 150.0], [800.0, 800.0]), timeouts=0, policy_version=2)
    s = acc.record(episode=4, mode="training", epsilon=0.1)
    assert s.steps == 2
    assert s.total_reward == pytest.approx(3.0)
    assert s.mean_support_rate == pytest.approx(0.75)
    assert s.mean_total_qos == pytest.approx(15.0)
    assert s.mean_overlap == pytest.approx(0.3)
    assert s.energy_consumed_j_per_uav == (200.0, 200.0)
    assert s.energy_consumed_j == 400.0  # the fleet's total
    assert s.final_residual_j_per_uav == (800.0, 800.0)
    assert s.mean_final_residual_j == 800.0
    assert s.mean_residual_j == pytest.approx((925.0 + 800.0) / 2)
    assert s.move_timeouts == 1 and s.policy_version == 3
    assert "episode 4 [training]" in s.one_line()
    columns = {k: float(v[0]) for k, v in acc.columns().items()}
    assert columns == s.to_row()
    assert {k: v for k, v in s.summary_entry().items() if k in EPISODE_COLUMNS} == columns
    assert s.summary_entry()["energy_consumed_j_per_uav"] == [200.0, 200.0]
    acc.reset()
    assert acc.record(5, "inference").steps == 0


def test_the_record_travels_through_the_message_and_back():
    """from_msg(msg_fields()) is the identity, per-UAV arrays under the message's names; the fleet's total
    energy of a message is the sum of its per-UAV array."""
    acc = EpisodeAccumulator(1, n_uavs=3)
    acc.add(one_step(0.5, 0.25, 3.0, 0.1, [10.0, 20.0, 30.5], [90.0, 80.0, 69.5]), timeouts=2,
            policy_version=7)
    record = acc.record(episode=9, mode="inference", epsilon=0.0)
    fields = record.msg_fields()
    assert fields["energy_consumed_j"] == (10.0, 20.0, 30.5)
    assert fields["final_residual_j"] == (90.0, 80.0, 69.5)
    assert "energy_consumed_j_per_uav" not in fields
    msg = SimpleNamespace(**fields)
    assert EpisodeRecord.from_msg(msg) == record
    assert EpisodeRecord.from_msg(msg).energy_consumed_j == 60.5


def test_inactive_episodes_stop_counting():
    """Offline, an episode whose batteries are all empty stops counting: its row is left as it was."""
    acc = EpisodeAccumulator(2, n_uavs=1)
    step = StepMetrics(np.array([1.0, 1.0]), np.array([1.0, 0.5]), np.ones(2), np.zeros(2),
                       np.array([[5.0], [7.0]]), np.array([[10.0], [20.0]]))
    acc.add(step)
    acc.add(StepMetrics(np.array([2.0, 2.0]), np.zeros(2), np.ones(2), np.ones(2),
                        np.array([[1.0], [1.0]]), np.array([[9.0], [0.0]])), active=np.array([True, False]))
    c = acc.columns()
    np.testing.assert_array_equal(c["total_reward"], [3.0, 1.0])
    np.testing.assert_array_equal(c["mean_support_rate"], [0.5, 0.5])
    np.testing.assert_array_equal(c["energy_consumed_j"], [6.0, 7.0])
    np.testing.assert_array_equal(c["mean_final_residual_j"], [9.0, 20.0])
    assert acc.record(0, b=1).steps == 1 and acc.record(0, b=0).steps == 2


def test_old_column_names_still_load(tmp_path):
    """metrics.csv and eval_*.npz written with the names before EPISODE_COLUMNS read as the current ones."""
    old = ["episode", "total_reward", *OLD_COLUMN_NAMES, "epsilon", "critic_loss", "actor_loss", "updates"]
    assert len(old) == len(CSV_COLUMNS)  # same order: a run resumed by the new trainer appends matching rows
    path = tmp_path / "metrics.csv"
    path.write_text(",".join(old) + "\n" + ",".join(str(float(i)) for i in range(len(old))) + "\n")
    m = read_metrics(path)
    assert list(m) == list(CSV_COLUMNS)
    assert {k: float(v[0]) for k, v in m.items()} == {k: float(i) for i, k in enumerate(CSV_COLUMNS)}
    Evaluation({"support_rate": np.ones(3)}, {"support_rate": np.full(2, 0.5), "energy_final_j": np.ones(2)}
               ).save(str(tmp_path / "eval.npz"))
    ev = Evaluation.load(str(tmp_path / "eval.npz"))
    assert set(ev.episodes) == {"mean_support_rate", "mean_final_residual_j"}
    assert set(ev.curves) == {"support_rate"}  # per-step curves keep their names
    assert current_names({"mean_overlap": 1, "overlap": 2}) == {"mean_overlap": 2}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, object]:
    """On one tiny profile: an offline metrics.csv, a fleet summary.json and a qmacn-analyze episodes.csv."""
    root = tmp_path_factory.mktemp("metrics")
    profile = write_small_profile(root / "small.yaml")
    # offline: the trainer's metrics.csv (random walk: no networks to build)
    run = train(load_config(profile), RunSpec("random", "random", "none", 0, 2), root / "offline")
    with (run.directory / "metrics.csv").open(newline="") as fh:
        offline = list(csv.DictReader(fh))
    # fleet: the sim's loop playing ACTIONS in 2 episodes, its summary.json
    env = MobileAccessEnv(load_env_config(str(profile)), batch_size=1, seed=SEED)
    settings = build(SimSettings, dict(seed=SEED, training_episodes=1, inference_episodes=1,
                                       move_timeout_s=1.0, startup_timeout_s=10.0, sync="async"), "sim")
    loop = SimLoop(env, load_section(profile, "training", TrainingConfig), settings)
    now = 0.0
    loop.tick(now, Peers(True, (True,) * N_UAVS, True))
    for _ in range(10 * STEPS):
        now += 0.01
        loop.tick(now, Peers(True, (True,) * N_UAVS, True))
        if loop.phase == DONE:
            break
        episode, step = loop.lockstep.key
        for m, a in enumerate(ACTIONS[step]):
            assert loop.on_move(now, m, episode, step, int(a), 1)[0] is None
    write_summary(root / "summary.json", loop.statistics(now))
    fleet = json.loads((root / "summary.json").read_text())["per_episode"]
    # bag: a synthetic fleet run recorded and analysed by qmacn-analyze
    recorded = synthetic_run(n_episodes=2, steps=STEPS, n_uavs=N_UAVS)
    write_run(root / "bag", recorded)
    assert analyze([str(root / "bag"), "--out", str(root / "analysis")]) == 0
    with (root / "analysis" / "episodes.csv").open(newline="") as fh:
        bag = list(csv.DictReader(fh))
    live = [r.msg for r in recorded if r.topic == TOPIC_METRICS]
    return {"profile": profile, "offline": offline, "fleet": fleet, "bag": bag, "live": live}


def test_the_three_outputs_name_the_shared_quantities_alike(outputs):
    shared = {"episode", *EPISODE_COLUMNS}
    for name in ("offline", "fleet", "bag"):
        rows = outputs[name]
        assert len(rows) == 2
        columns = set(rows[0])
        assert shared <= columns, f"{name} lacks {shared - columns}"
        assert not columns & set(OLD_COLUMN_NAMES), f"{name} still writes {columns & set(OLD_COLUMN_NAMES)}"
    assert "epsilon" in outputs["offline"][0] and "epsilon" in outputs["fleet"][0]


def test_equal_steps_give_equal_metrics_offline_and_on_the_fleet(outputs):
    """The fleet's episodes replayed offline (same episode seeds, same moves) give the same columns."""
    config = load_env_config(str(outputs["profile"]))
    for entry in outputs["fleet"]:
        seeds = [fleet_episode_seed(SEED, entry["episode"], 1)]   # the fixture trains 1 episode
        offline = run_episodes(config, seeds, lambda _obs, t: ACTIONS[t][None])
        for k in EPISODE_COLUMNS:
            assert float(offline[k][0]) == entry[k], k  # one accumulator, the same sums in the same order
        assert entry["steps"] == STEPS and entry["policy_version"] == 1


def test_the_bag_rebuilds_the_accumulators_values(outputs):
    """episodes.csv's columns of a recorded run equal the sim's accumulator's (the live EpisodeMetrics)."""
    for row, msg in zip(outputs["bag"], outputs["live"], strict=True):
        assert row["matches_live"] == "yes"
        live = {k: getattr(msg, k) for k in EPISODE_COLUMNS if hasattr(msg, k)}
        live["energy_consumed_j"] = float(np.sum(msg.energy_consumed_j))
        live["mean_final_residual_j"] = float(np.mean(msg.final_residual_j))
        for k in EPISODE_COLUMNS:
            assert float(row[k]) == pytest.approx(float(live[k]), rel=1e-9), k


def accumulated(steps: list[StepMetrics], n_uavs: int) -> dict[str, float]:
    """episodes.csv's metric columns as the accumulator gives them for ``steps`` (one episode)."""
    acc = EpisodeAccumulator(1, n_uavs)
    for step in steps:
        acc.add(step)
    record = acc.record(0)
    per_uav = {f"{name}_uav{m}": v for name in ("energy_consumed_j", "final_residual_j")
               for m, v in enumerate(getattr(record, f"{name}_per_uav"))}
    return {**{k: float(v[0]) for k, v in acc.columns().items()}, **per_uav}


def without_step(steps: list[StepMetrics], k: int) -> list[StepMetrics]:
    """``steps`` with step ``k`` (1-based) lost: its energy is used in step k + 1 (bag/metrics.py)."""
    lost, after = steps[k - 1], steps[k]
    merged = dataclasses.replace(after, energy_used_j=lost.energy_used_j + after.energy_used_j)
    return [*steps[:k - 1], merged, *steps[k + 1:]]


@pytest.mark.parametrize("lost", [None, 3])
def test_episodes_csv_is_the_accumulator_of_the_bags_steps(tmp_path, lost):
    """Each row of qmacn-analyze's episodes.csv holds what EpisodeAccumulator gives for the steps the bag
    holds (every EPISODE_COLUMNS value and per-UAV energy); with the UserStates of a step lost, for the
    steps left, which differ from the whole episode's (so the comparison can fail)."""
    fed: list[list[StepMetrics]] = []
    run = synthetic_run(n_episodes=3, steps=6, n_uavs=3, n_users=7, seed=5, inference_from=2, fed=fed)
    expected = [accumulated(steps, 3) for steps in fed]
    if lost is not None:
        (i,) = [i for i, r in enumerate(run)
                if r.topic == TOPIC_USERS and (r.msg.episode, r.msg.step) == (1, lost)]
        run.pop(i)
        expected[1] = accumulated(without_step(fed[1], lost), 3)
        whole = accumulated(fed[1], 3)
        changed = {k for k, v in whole.items() if v != pytest.approx(expected[1][k], rel=1e-6)}
        assert {"total_reward", "mean_total_qos", "mean_residual_j"} <= changed
    write_run(tmp_path / "bag", run)
    assert analyze([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == (0 if lost is None else 3)
    with (tmp_path / "out" / "episodes.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(expected) == 3
    for row, values in zip(rows, expected, strict=True):
        assert len(values) == len(EPISODE_COLUMNS) + 2 * 3
        for name, value in values.items():
            assert float(row[name]) == pytest.approx(value, rel=1e-12, abs=1e-9), (row["episode"], name)
    assert len({row["mean_total_qos"] for row in rows}) == 3  # values that vary: a constant would not test


def test_the_message_names_the_columns():
    msg = (Path(__file__).resolve().parents[1] / "msg_defs" / "msg" / "EpisodeMetrics.msg").read_text()
    fields = {line.split()[1] for line in msg.splitlines() if line and not line.startswith("#")}
    assert set(EPISODE_COLUMNS) - fields == {"mean_final_residual_j"}  # final_residual_j's mean over UAVs
