"""Offline trainer: reproducibility, exact resume (hook and SIGKILL), metric sanity, CLI errors."""

import dataclasses
import filecmp
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from qmacn_ros.env.energy import battery_energy_j
from qmacn_ros.experiments import train_cli
from qmacn_ros.experiments.aggregate import read_metrics
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import train
from qmacn_ros.interface.profile import ProjectConfig, load_config
from qmacn_ros.learning.checkpoint import load_checkpoint
from qmacn_ros.schema import ConfigError, replace

ROOT = Path(__file__).resolve().parents[1]
SMALL_YAML = """
env:
  world: {episode_s: 200.0, step_s: 10.0}
training: {learning_starts: 32, parallel_episodes: 2, checkpoint_every: 2}
experiment: {inference_episodes: 2}
"""


def small_project(**training) -> ProjectConfig:
    p = load_config(ROOT / "config" / "default.yaml")
    env = replace(p.env, "env", world=replace(p.env.world, "env.world", episode_s=200.0))
    tc = replace(
        p.training, "training", learning_starts=32, parallel_episodes=2, checkpoint_every=2, **training
    )
    ex = replace(p.experiment, "experiment", inference_episodes=2)
    return dataclasses.replace(p, env=env, training=tc, experiment=ex)


@pytest.mark.slow  # three short trainings each
@pytest.mark.parametrize("algo", ["qmacn", "cmarl"])
def test_same_seed_same_metrics_and_exact_resume(tmp_path, algo):
    project = small_project()
    spec = RunSpec(algo, algo, "dual", 3, 7)
    full = train(project, spec, tmp_path / "full")
    again = train(project, spec, tmp_path / "again")
    assert full.completed and again.completed
    assert filecmp.cmp(full.directory / "metrics.csv", again.directory / "metrics.csv", shallow=False)
    cut = train(project, spec, tmp_path / "cut", stop_after_episodes=3)
    assert not cut.completed and cut.episodes_done == 4 and (tmp_path / "cut" / "resume.pt").exists()
    resumed = train(project, spec, tmp_path / "cut")
    assert resumed.completed and not (tmp_path / "cut" / "resume.pt").exists()
    assert filecmp.cmp(full.directory / "metrics.csv", resumed.directory / "metrics.csv", shallow=False)
    a = torch.load(full.directory / "final.pt", weights_only=True)
    b = torch.load(resumed.directory / "final.pt", weights_only=True)
    for sa, sb in zip(a["actors"], b["actors"], strict=True):
        assert all(torch.equal(sa[k], sb[k]) for k in sa)
    ev_a = np.load(full.directory / "eval_noisy.npz")
    ev_b = np.load(resumed.directory / "eval_noisy.npz")
    assert all(np.array_equal(ev_a[k], ev_b[k]) for k in ev_a.files)
    other = train(project, RunSpec(algo, algo, "dual", 4, 7), tmp_path / "other")
    assert not filecmp.cmp(full.directory / "metrics.csv", other.directory / "metrics.csv", shallow=False)


def test_metrics_are_sane(tmp_path):
    project = small_project()
    full_charge = replace(project.env.uav, "env.uav", initial_charge=[1.0, 1.0])
    project = dataclasses.replace(project, env=replace(project.env, "env", uav=full_charge))
    out = train(project, RunSpec("cmarl", "cmarl", "none", 0, 6), tmp_path / "run")
    m = read_metrics(out.directory / "metrics.csv")
    battery = battery_energy_j(project.env.uav)
    assert np.array_equal(m["episode"], np.arange(6))
    assert np.all((m["mean_support_rate"] >= 0) & (m["mean_support_rate"] <= 1))
    assert np.all(m["total_reward"] >= 0) and np.all(m["mean_total_qos"] >= 0)
    assert np.all(m["energy_consumed_j"] > 0)
    assert np.all(m["mean_final_residual_j"] < m["mean_residual_j"])
    assert np.all(m["mean_residual_j"] < battery)
    # what the fleet used is what its batteries lost (4 UAVs starting full)
    np.testing.assert_allclose(m["energy_consumed_j"], 4 * (battery - m["mean_final_residual_j"]), rtol=1e-9)
    assert np.all(np.diff(m["epsilon"]) < 0)
    # 20 steps x 2 episodes = 40 transitions >= learning_starts after the first chunk: 2 rounds per chunk
    np.testing.assert_array_equal(m["updates"], [2, 2, 4, 4, 6, 6])
    assert np.all(np.isfinite(m["critic_loss"]))


def test_random_walk_runs_without_networks(tmp_path):
    out = train(small_project(), RunSpec("random", "random", "none", 0, 3), tmp_path / "r")
    ckpt = torch.load(out.directory / "final.pt", weights_only=True)
    assert ckpt["algo"] == "random" and ckpt["actors"] == []
    assert np.all(np.isnan(read_metrics(out.directory / "metrics.csv")["critic_loss"]))


# qmacn-train that stops for good just before its second checkpoint (after episode 4), so that the test
# kills it at the same point every time (a kill at a poll of resume.pt raced the end of the run)
HANG_AT_SECOND_CHECKPOINT = """
import sys, threading
from qmacn_ros.experiments import train_cli, trainer
save, calls = trainer._save_batch_checkpoint, []
def save_or_hang(batch, done):
    calls.append(done)
    if len(calls) == 2:
        print(f"hanging before the checkpoint of episode {done}", flush=True)
        threading.Event().wait()
    save(batch, done)
trainer._save_batch_checkpoint = save_or_hang
sys.exit(train_cli.main(sys.argv[1:]))
"""


@pytest.mark.slow
def test_killed_run_resumes_to_the_same_result(tmp_path):
    cfg = tmp_path / "small.yaml"
    cfg.write_text(SMALL_YAML)
    args = [
        "--config",
        str(cfg),
        "--algo",
        "qmacn",
        "--noise",
        "state",
        "--episodes",
        "24",
        "--seed",
        "5",
        "--no-progress",
    ]
    assert train_cli.main([*args, "--out", str(tmp_path / "full")]) == 0
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    victim = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-c", HANG_AT_SECOND_CHECKPOINT, *args, "--out", str(victim)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:   # wait for the victim to say it hangs (or for its end: EOF), then kill it there
        said = next((line for line in proc.stdout if line.startswith("hanging")), None)
        assert said == "hanging before the checkpoint of episode 4\n", f"the run ended first ({proc.wait()})"
        # killed between checkpoints: resume.pt holds episode 2, metrics.csv has rows past it to drop
        assert len((victim / "metrics.csv").read_text().splitlines()) == 1 + 4
        assert load_checkpoint(victim / "resume.pt")["progress"]["episodes_done"] == 2
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.stdout.close()
    assert proc.wait() == -signal.SIGKILL
    assert not (victim / "summary.json").exists()
    assert train_cli.main([*args, "--out", str(victim)]) == 0
    assert filecmp.cmp(tmp_path / "full" / "metrics.csv", victim / "metrics.csv", shallow=False)


def test_train_cli_rejects_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("training: {gamma: 1.5}\n")
    assert train_cli.main(["--config", str(bad), "--algo", "qmacn", "--out", str(tmp_path / "o")]) == 2
    assert "training.gamma" in capsys.readouterr().err
    assert train_cli.main(["--config", str(tmp_path / "none.yaml"), "--algo", "qmacn", "--out", "x"]) == 2
    assert "not found" in capsys.readouterr().err
    good = ROOT / "config" / "default.yaml"
    assert train_cli.main(["--config", str(good), "--algo", "qmacn", "--hidden", "4", "--out", "x"]) == 2
    for argv in (
        ["--algo", "dqn"],
        ["--algo", "qmacn", "--episodes", "0"],
        ["--algo", "qmacn", "--seed", "-1"],
        ["--algo", "qmacn", "--noise", "wind"],
        ["--algo", "qmacn", "--lr-actor", "nan"],
    ):
        with pytest.raises(SystemExit) as exc:
            train_cli.main(["--config", str(good), "--out", "x", *argv])
        assert exc.value.code == 2


def test_profiles_load_and_bad_sections_name_the_key(tmp_path):
    for name in ("default", "paper"):
        p = load_config(ROOT / "config" / f"{name}.yaml")
        assert p.training.buffer_capacity == 50_000 and p.training.batch_size == 32
        assert p.training.gamma == 0.98 and p.experiment.episodes == 10_000
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiment: {benchmarks: [qmacn, qmacn]}\n")
    with pytest.raises(ConfigError, match=r"experiment.benchmarks"):
        load_config(bad)
    bad.write_text("training: {parallel_episodes: 0}\n")
    with pytest.raises(ConfigError, match=r"training.parallel_episodes"):
        load_config(bad)
