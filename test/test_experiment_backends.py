"""qmacn-experiment batching and backends: batch plans; the same results batched, run by run, on Ray."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from qmacn_ros.experiments import experiment_cli
from qmacn_ros.experiments.batching import plan_batches, run_bytes
from qmacn_ros.experiments.plan import experiment_plan, quick_profile
from qmacn_ros.interface.profile import load_config

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "config" / "default.yaml")


def tiny_profile(tmp_path: Path) -> str:
    """--quick with only two benchmarks and no studies, written as a profile file."""
    data = yaml.safe_load((ROOT / "config" / "default.yaml").read_text())
    data["experiment"]["benchmarks"] = ["qmacn", "qmacn_dual", "random"]
    data["experiment"]["quick"].update(hidden_sweep=[], learning_rates=[])
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_auto_batches_group_compatible_runs_and_fit_memory() -> None:
    project = quick_profile(load_config(CONFIG))
    specs = experiment_plan(project)
    batches = plan_batches(project, specs, None, jobs=2)
    assert sorted((s.name, s.seed) for b in batches for s in b) == sorted((s.name, s.seed) for s in specs)
    quantum = [b for b in batches if b[0].algo == "qmacn"]
    # QMACN ideal/state/action/dual and the learning-rate study share one shape: 2 batches for 2 jobs
    assert len(quantum) == 2
    assert {s.name for b in quantum for s in b} >= {"qmacn", "qmacn_dual", "qmacn_lr0.01"}
    assert batches[0][0].algo == "qmacn"  # the expensive batches first
    widths = {s.classical_hidden for b in batches for s in b if s.name.startswith("cmarl_w")}
    for b in batches:
        assert len({(s.algo, s.classical_hidden) for s in b}) == 1  # never mixes shapes
    assert widths == {2, 64}
    assert all(len(b) == 1 for b in plan_batches(project, specs, 1, jobs=2))
    tight = plan_batches(project, specs, None, jobs=1, memory_bytes=2 * 3 * run_bytes(project, specs[0]))
    assert max(len(b) for b in tight if b[0].algo == "qmacn") <= 3  # 3 runs fit the budget


def _metrics(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.glob("runs/*/seed*/metrics.csv"))}


@pytest.mark.slow  # starts Ray
def test_batched_run_by_run_and_ray_give_the_same_results(tmp_path: Path) -> None:
    profile = tiny_profile(tmp_path)
    common = ["--config", profile, "--quick", "--no-progress"]
    batched, single, on_ray = tmp_path / "batched", tmp_path / "single", tmp_path / "ray"
    assert experiment_cli.main([*common, "--out", str(batched), "--jobs", "1"]) == 0
    assert experiment_cli.main([*common, "--out", str(single), "--jobs", "1", "--batch-runs", "1"]) == 0
    pytest.importorskip("ray")
    assert experiment_cli.main([*common, "--out", str(on_ray), "--jobs", "2", "--backend", "ray"]) == 0
    reference = _metrics(batched)
    assert len(reference) == 3 * 2  # 3 benchmarks x 2 seeds
    assert _metrics(single) == reference
    assert _metrics(on_ray) == reference
    for root in (batched, single, on_ray):
        assert (root / "results.md").exists()
        assert sorted(p.relative_to(root) for p in root.glob("runs/*/seed*/summary.json")) == sorted(
            p.relative_to(batched) for p in batched.glob("runs/*/seed*/summary.json"))


def test_batch_runs_argument_is_validated(tmp_path: Path) -> None:
    for bad in ("0", "many", "-2"):
        with pytest.raises(SystemExit) as exc:
            experiment_cli.main(["--config", CONFIG, "--out", str(tmp_path / "o"), "--batch-runs", bad])
        assert exc.value.code == 2
    with pytest.raises(SystemExit):
        experiment_cli.main(["--config", CONFIG, "--out", str(tmp_path / "o"), "--backend", "slurm"])
    assert experiment_cli.batch_runs_arg("auto") is None and experiment_cli.batch_runs_arg("4") == 4

