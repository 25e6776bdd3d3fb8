"""qmacn-experiment --quick smoke test (files and sane values), the run plan, the verdicts."""

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from qmacn_ros.experiments import experiment_cli
from qmacn_ros.experiments.aggregate import Summary, moving_average, summarize
from qmacn_ros.experiments.plan import experiment_plan, rename_old_run_folders
from qmacn_ros.experiments.report import relative, verdict
from qmacn_ros.interface.profile import load_config
from qmacn_ros.schema import replace

ROOT = Path(__file__).resolve().parents[1]
CONFIG = str(ROOT / "config" / "default.yaml")


@pytest.mark.slow
def test_quick_experiment_writes_everything_and_resumes(tmp_path):
    out = tmp_path / "exp"
    assert (
        experiment_cli.main(
            ["--config", CONFIG, "--out", str(out), "--quick", "--jobs", "1", "--no-progress"]
        )
        == 0
    )
    for fig in ("training", "hidden_sweep", "lr_study", "inference", "energy"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
    text = (out / "results.md").read_text()
    for heading in ("Table training", "Table inference", "Energy", "claims", "static k-means"):
        assert heading in text
    assert "+21.27 %" in text and "+46.96 %" in text  # the paper's numbers beside ours
    quick = load_config(CONFIG).experiment.quick
    summaries = sorted(out.glob("runs/*/seed*/summary.json"))
    assert len(summaries) == len(
        experiment_plan(
            experiment_cli.resolve(
                experiment_cli.parser().parse_args(["--config", CONFIG, "--out", str(out), "--quick"])
            )
        )
    )
    for path in summaries:
        with (path.parent / "metrics.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        assert len(rows) == quick.episodes
        support = np.array([float(r["mean_support_rate"]) for r in rows])
        assert np.all((support >= 0) & (support <= 1))
        assert not (path.parent / "resume.pt").exists() and (path.parent / "final.pt").exists()
    cmarl = json.loads((out / "runs" / "cmarl" / "seed0" / "summary.json").read_text())
    qmacn = json.loads((out / "runs" / "qmacn" / "seed0" / "summary.json").read_text())
    assert abs(cmarl["parameters"]["actor"] - qmacn["parameters"]["actor"]) <= 13  # matched: one hidden unit
    before = {p: p.stat().st_mtime_ns for p in out.glob("runs/*/seed*/metrics.csv")}
    assert (
        experiment_cli.main(
            ["--config", CONFIG, "--out", str(out), "--quick", "--jobs", "1", "--no-progress"]
        )
        == 0
    )
    assert before == {p: p.stat().st_mtime_ns for p in out.glob("runs/*/seed*/metrics.csv")}  # nothing re-run
    # the same folder with another configuration is refused; one that only adds runs is not
    assert experiment_cli.main(["--config", CONFIG, "--out", str(out), "--quick", "--episodes", "5"]) == 2
    stamp = json.loads((out / "experiment.json").read_text())["config"]
    more = json.loads(json.dumps(stamp))
    more["experiment"]["seeds"] += 1
    more["experiment"]["learning_rates"] = [*more["experiment"]["learning_rates"], 0.5]
    assert experiment_cli.extends(stamp, more) and not experiment_cli.extends(more, stamp)
    fewer = json.loads(json.dumps(stamp))
    fewer["experiment"]["benchmarks"] = fewer["experiment"]["benchmarks"][1:]
    assert not experiment_cli.extends(stamp, fewer)
    other = json.loads(json.dumps(stamp))
    other["training"]["gamma"] = 0.5
    assert not experiment_cli.extends(stamp, other)


def test_plan_counts_runs():
    p = load_config(CONFIG)
    plan = experiment_plan(p)
    n = p.experiment.seeds
    assert len(plan) == n * (6 + len(p.experiment.hidden_sweep) + 2)
    assert plan[0].algo == "qmacn" and {s.name for s in plan} >= {"qmacn_dual", "cmarl_w64", "qmacn_lr0.01"}
    assert len({(s.name, s.seed) for s in plan}) == len(plan)


def test_cmarl_at_width_w_has_one_name():
    """The width sweep's run at 64 is the cmarl_w64 benchmark's run (one name, one run per seed)."""
    project = load_config("config/default.yaml")
    ex = replace(project.experiment, "experiment", benchmarks=["qmacn", "cmarl_w64"], hidden_sweep=[2, 64])
    names = [s.name for s in experiment_plan(dataclasses.replace(project, experiment=ex))]
    assert names.count("cmarl_w64") == ex.seeds and names.count("cmarl_w2") == ex.seeds
    assert not any(n.startswith("cmarl_h") for n in names)


def test_run_folders_of_the_old_width_name_are_renamed(tmp_path):
    for name in ("cmarl_h16", "cmarl_hx", "cmarl"):
        (tmp_path / "runs" / name / "seed0").mkdir(parents=True)
    rename_old_run_folders(tmp_path)
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["cmarl", "cmarl_hx", "cmarl_w16"]
    assert (tmp_path / "runs" / "cmarl_w16" / "seed0").is_dir()


def test_verdicts_and_summaries():
    hi, lo = summarize([10.0, 11.0, 10.5, 10.2]), summarize([5.0, 5.5, 5.2, 4.9])
    assert verdict(hi, lo).startswith("holds (")
    assert verdict(lo, hi).startswith("does not hold, reversed")
    noisy = summarize([1.0, 9.0, 5.0])
    assert "not significant" in verdict(summarize([1.5, 9.5, 5.5]), noisy)
    assert verdict(Summary(1.0, float("nan"), 1, (1.0,)), Summary(0.0, float("nan"), 1, (0.0,))).endswith(
        "no test)"
    )
    assert verdict(summarize([]), lo) == "not measured"
    s = summarize([1.0, 2.0, 3.0])
    assert s.mean == 2.0 and s.half_width == pytest.approx(4.302653 * 1.0 / np.sqrt(3), rel=1e-5)
    assert relative(12.0, 10.0) == pytest.approx(20.0) and relative(8.0, -10.0) == pytest.approx(180.0)
    np.testing.assert_allclose(moving_average(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1.0, 2.0, 4.0, 6.0])


def test_experiment_cli_rejects_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiment: {inference_noise: storm}\n")
    assert experiment_cli.main(["--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "experiment.inference_noise" in capsys.readouterr().err
    for argv in (["--jobs", "0"], ["--seeds", "x"], ["--episodes", "-3"]):
        with pytest.raises(SystemExit) as exc:
            experiment_cli.main(["--config", CONFIG, "--out", str(tmp_path / "o"), *argv])
        assert exc.value.code == 2


def test_the_recorded_profile_names_the_engine_and_old_folders_count_as_torch(tmp_path):
    """``kernel: auto`` is recorded as the engine that runs; a folder written before the key existed
    ran the torch engine, so it resumes with ``kernel: torch`` and is refused with the native kernel."""
    from qmacn_ros.quantum.native import build

    args = experiment_cli.parser().parse_args(["--config", CONFIG, "--out", str(tmp_path), "--quick"])
    project = experiment_cli.resolve(args)
    engine = "native" if build.load() is not None else "torch"
    assert project.actor.kernel == project.critic.kernel == engine
    old = json.loads(json.dumps(experiment_cli.config_dict(project)))
    for section in ("actor", "critic"):
        del old[section]["kernel"]
    (tmp_path / "experiment.json").write_text(json.dumps({"config": old}))
    torch_profile = experiment_cli.dataclasses.replace(
        project, actor=experiment_cli.dataclasses.replace(project.actor, kernel="torch"),
        critic=experiment_cli.dataclasses.replace(project.critic, kernel="torch"))
    experiment_cli._check_folder(tmp_path, torch_profile)  # accepted (and re-stamped with the key)
    assert json.loads((tmp_path / "experiment.json").read_text())["config"]["critic"]["kernel"] == "torch"
    if engine == "native":
        with pytest.raises(experiment_cli.ConfigError, match="another configuration"):
            experiment_cli._check_folder(tmp_path, project)
