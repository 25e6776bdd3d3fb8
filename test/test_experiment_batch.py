"""Runs trained as one batch are the same runs as alone; batch checkpoints resume exactly."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from qmacn_ros.experiments.plan import quick_profile
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import batch_key, train, train_batch
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning import load_checkpoint
from qmacn_ros.schema import replace

ROOT = Path(__file__).resolve().parents[1]
# Tolerance of "the same run": a batch evaluates R circuits with batched matrix products where a run
# alone has R = 1; the products are the same kernels per run, so the results have been bit-identical
# here, but BLAS does not promise it. 1e-5 on angles/weights of size ~1 after 200 Adam steps of
# lr <= 1e-3 is far below any step (>= 1e-3 * |update|) and far above float32 rounding (~1e-7).
TOLERANCE = 1e-5
LOSS_COLUMNS = ("critic_loss", "actor_loss")  # metrics.csv columns computed by the updates


def profile(updates_per_episode: int = 25):
    p = quick_profile(load_config(ROOT / "config" / "default.yaml"))
    training = replace(p.training, "training", updates_per_episode=updates_per_episode, parallel_episodes=2)
    return dataclasses.replace(p, training=training)


def specs(algo: str, episodes: int = 8) -> list[RunSpec]:
    return [RunSpec(algo, algo, "none", 0, episodes), RunSpec(f"{algo}_dual", algo, "dual", 1, episodes),
            RunSpec(f"{algo}_state", algo, "state", 2, episodes), RunSpec(f"{algo}_action", algo, "action", 3,
                                                                        episodes)]


def parameters(path: Path) -> list[torch.Tensor]:
    data = load_checkpoint(path)
    return [t for sd in [*data["actors"], data["critic"]] for t in sd.values()]


def csv_rows(path: Path) -> list[list[str]]:
    return [line.split(",") for line in path.read_text().splitlines()]


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["qmacn", "cmarl"])
def test_run_in_a_batch_is_the_run_alone(tmp_path: Path, algo: str) -> None:
    project, plan = profile(), specs(algo)
    assert len({batch_key(project, s) for s in plan}) == 1
    train_batch(project, plan, [s.directory(tmp_path / "batch") for s in plan], evaluate_after=False)
    for s in plan:
        train(project, s, s.directory(tmp_path / "alone"), evaluate_after=False)
    for s in plan:
        batched, alone = s.directory(tmp_path / "batch"), s.directory(tmp_path / "alone")
        rows_b, rows_a = csv_rows(batched / "metrics.csv"), csv_rows(alone / "metrics.csv")
        assert len(rows_b) == 1 + s.episodes
        # the first episodes (one chunk, before any update) play identical actions: identical episode
        # metrics; the losses of the chunk's updates agree to TOLERANCE (batched products, see above)
        header = rows_b[0]
        assert header == rows_a[0]
        losses = [header.index(k) for k in LOSS_COLUMNS]
        for row_b, row_a in zip(rows_b[1:3], rows_a[1:3], strict=True):
            assert [x for i, x in enumerate(row_b) if i not in losses] == [
                x for i, x in enumerate(row_a) if i not in losses]
            assert [float(row_b[i]) for i in losses] == pytest.approx([float(row_a[i]) for i in losses],
                                                                      rel=TOLERANCE)
        final = load_checkpoint(batched / "final.pt")
        assert final["learner"]["updates"] == 200
        for tb, ta in zip(parameters(batched / "final.pt"), parameters(alone / "final.pt"), strict=True):
            assert torch.allclose(tb, ta, rtol=0.0, atol=TOLERANCE)
        init = parameters(batched / "init.pt")
        assert any(not torch.equal(a, b) for a, b in zip(init, parameters(batched / "final.pt"), strict=True))


def test_incompatible_runs_are_not_one_batch(tmp_path: Path) -> None:
    project = profile()
    mixed = [RunSpec("qmacn", "qmacn", "none", 0, 4), RunSpec("cmarl", "cmarl", "none", 0, 4)]
    assert batch_key(project, mixed[0]) != batch_key(project, mixed[1])
    with pytest.raises(ValueError, match="batch"):
        train_batch(project, mixed, [s.directory(tmp_path) for s in mixed], evaluate_after=False)


SCRIPT = """
import sys
from pathlib import Path
sys.path.insert(0, {test_dir!r})
from test_experiment_batch import profile, specs
from qmacn_ros.experiments.trainer import train_batch
plan = specs("qmacn", 12)
p = profile(4)
import dataclasses
from qmacn_ros.schema import replace
p = dataclasses.replace(p, training=replace(p.training, "training", checkpoint_every=2))
root = Path(sys.argv[1])
train_batch(p, plan, [s.directory(root) for s in plan], evaluate_after=False)
"""


@pytest.mark.slow
def test_batch_resumes_bit_identically_after_sigkill(tmp_path: Path) -> None:
    script = SCRIPT.format(test_dir=str(Path(__file__).parent))
    ref, killed = tmp_path / "ref", tmp_path / "killed"
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    subprocess.run([sys.executable, "-c", script, str(ref)], check=True, env=env, timeout=600)
    proc = subprocess.Popen([sys.executable, "-c", script, str(killed)], env=env)
    probe = specs("qmacn", 12)[0].directory(killed) / "metrics.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:  # kill once a few chunks (and checkpoints) are done
        if probe.exists() and len(probe.read_text().splitlines()) >= 6:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = specs("qmacn", 12)[0].directory(killed)
    assert not (first / "summary.json").exists() and (first / "resume.pt").exists()  # really interrupted
    subprocess.run([sys.executable, "-c", script, str(killed)], check=True, env=env, timeout=600)
    for s in specs("qmacn", 12):
        got, want = s.directory(killed), s.directory(ref)
        assert (got / "metrics.csv").read_bytes() == (want / "metrics.csv").read_bytes()
        for a, b in zip(parameters(got / "final.pt"), parameters(want / "final.pt"), strict=True):
            assert torch.equal(a, b)
        assert not (got / "resume.pt").exists()


def test_interrupted_batch_checkpoint_rolls_back_or_forward(tmp_path: Path) -> None:
    from qmacn_ros.experiments.trainer import COMMIT, RESUME, RESUME_NEXT, _recover_checkpoints

    dirs = [tmp_path / f"r{i}" for i in range(3)]
    for d in dirs:
        d.mkdir()
        (d / RESUME).write_text("old")
    (dirs[0] / RESUME_NEXT).write_text("new")  # killed while writing the new checkpoints: roll back
    _recover_checkpoints(dirs)
    assert [(d / RESUME).read_text() for d in dirs] == ["old"] * 3
    assert not any((d / RESUME_NEXT).exists() for d in dirs)
    for d in dirs:
        (d / RESUME_NEXT).write_text("new")
    (dirs[0] / COMMIT).write_text("4")
    os.replace(dirs[0] / RESUME_NEXT, dirs[0] / RESUME)  # killed while renaming: roll forward
    _recover_checkpoints(dirs)
    assert [(d / RESUME).read_text() for d in dirs] == ["new"] * 3
    assert not any((d / COMMIT).exists() or (d / RESUME_NEXT).exists() for d in dirs)


@pytest.mark.slow
def test_runs_resumed_at_different_episodes_catch_up_to_the_same_result(tmp_path: Path) -> None:
    p = profile(4)
    p = dataclasses.replace(p, training=replace(p.training, "training", checkpoint_every=2))
    plan = specs("qmacn", 10)
    ref, mixed = tmp_path / "ref", tmp_path / "mixed"
    train_batch(p, plan, [s.directory(ref) for s in plan], evaluate_after=False)
    dirs = [s.directory(mixed) for s in plan]
    first = train_batch(p, plan, dirs, evaluate_after=False, stop_after_episodes=4)
    assert [o.episodes_done for o in first] == [4] * 4
    train_batch(p, plan[:2], dirs[:2], evaluate_after=False, stop_after_episodes=8)  # two runs ahead
    train_batch(p, plan, dirs, evaluate_after=False)
    for s in plan:
        got, want = s.directory(mixed), s.directory(ref)
        assert (got / "metrics.csv").read_bytes() == (want / "metrics.csv").read_bytes()
        for a, b in zip(parameters(got / "final.pt"), parameters(want / "final.pt"), strict=True):
            assert torch.allclose(a, b, rtol=0.0, atol=TOLERANCE)


@pytest.mark.slow  # six short trainings: ~13 s together
@pytest.mark.parametrize("name", ["mlp_bounded", "qmacn_mlp_critic", "cmarl_quantum_critic",
                                  "qmacn_constant_critic", "cmarl_w64", "qmacn_dual_strong"])
def test_controls_and_strong_benchmarks_train_batched_and_evaluate(tmp_path: Path, name: str) -> None:
    from qmacn_ros.interface.benchmarks import BENCHMARKS
    from qmacn_ros.learning.algorithms import recipe

    b = BENCHMARKS[name]
    project = profile(4)
    plan = [RunSpec(name, b.algo, b.noise, seed, 4, classical_hidden=b.classical_hidden, regime=b.regime)
            for seed in (0, 1)]
    outcomes = train_batch(project, plan, [s.directory(tmp_path) for s in plan])
    assert all(o.completed for o in outcomes)
    for s in plan:
        d = s.directory(tmp_path)
        for f in ("eval_noisy.npz", "eval_noisy_strong.npz", "eval_trained.npz", "eval_untrained.npz"):
            assert (d / f).exists()
        final, init = load_checkpoint(d / "final.pt"), load_checkpoint(d / "init.pt")
        assert final["algo"] == b.algo and final["learner"]["updates"] > 0
        trained, initial = parameters(d / "final.pt"), parameters(d / "init.pt")
        assert any(not torch.equal(x, y) for x, y in zip(trained, initial, strict=True))
        kinds = final["architecture"]["actors"][0], final["architecture"]["critic"]
        r = recipe(b.algo)
        assert kinds[0].startswith("quantum" if r.actor == "quantum" else "mlp")
        assert kinds[1].startswith({"quantum": "quantum", "mlp": "mlp", "constant": "constant"}[r.critic])
        if b.regime == "strong":
            assert final["config"]["env"]["noise"]["regime"] == "strong"
        if b.classical_hidden:
            assert f"hidden={b.classical_hidden}" in kinds[0]
        assert init["progress"]["episodes_done"] == 0
