"""scripts/results_data.py: the committed raw data rebuild the same report."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest
import yaml
from test_experiment_backends import tiny_profile

from qmacn_ros.experiments import experiment_cli

ROOT = Path(__file__).resolve().parents[1]


def load_script():
    spec = importlib.util.spec_from_file_location("results_data", ROOT / "scripts" / "results_data.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def packed(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path, Path]:
    """(profile, experiment folder, docs folder with its raw.tar.xz) of one tiny --quick experiment."""
    tmp_path = tmp_path_factory.mktemp("packed")
    profile = tiny_profile(tmp_path)
    exp = tmp_path / "exp"
    assert experiment_cli.main(["--config", profile, "--quick", "--no-progress", "--out", str(exp),
                                "--jobs", "1"]) == 0
    dest = tmp_path / "docs" / "tiny"
    assert load_script().pack(exp, dest).stat().st_size > 0
    return profile, exp, dest


@pytest.mark.slow  # the packed fixture trains runs: ~10 s
def test_pack_and_rebuild_give_the_same_report(packed: tuple[str, Path, Path]) -> None:
    results_data = load_script()
    profile, exp, dest = packed
    tmp_path = dest.parents[1]
    (dest / "profile.yaml").write_text(Path(profile).read_text())
    # --quick shrinks the profile: rebuild from the profile as the runs saw it
    from qmacn_ros.experiments.plan import quick_profile
    from qmacn_ros.interface.profile import config_dict, load_config

    (dest / "profile.yaml").write_text(yaml.safe_dump(config_dict(quick_profile(load_config(profile)))))
    shutil.rmtree(exp / "figures")
    rebuilt = results_data.rebuild(dest)
    assert rebuilt.read_text() == (exp / "results.md").read_text()
    assert {p.name for p in (dest / "figures").glob("*.png")} >= {"training.png", "inference.png"}

    # rebuild-all: each experiment folder once (also when a study reaches it through a symlink), then the
    # study; a study's own schedule folders are not rebuilt as experiments
    study = tmp_path / "docs" / "study"
    (study / "u1").mkdir(parents=True)
    for name in ("profile.yaml", "raw.tar.xz"):
        shutil.copy(dest / name, study / "u1" / name)
    (study / "schedule.json").write_text("{}")
    (tmp_path / "docs" / "alias").symlink_to(dest, target_is_directory=True)
    (dest / "results.md").unlink()
    assert results_data.experiment_folders(tmp_path / "docs") == [dest]
    written = results_data.rebuild_all(tmp_path / "docs")
    assert written == [dest / "results.md", study / "results.md"]
    assert not (study / "u1" / "results.md").exists()
    # a study's schedule folder with a report of its own (a full-scale experiment) is rebuilt too
    shutil.copytree(study / "u1", study / "u2")
    (study / "u2" / "results.md").write_text("stale\n")
    assert results_data.experiment_folders(tmp_path / "docs") == sorted([dest, study / "u2"])
    assert (dest / "results.md").read_text() == (exp / "results.md").read_text()
    assert "selected_updates_per_episode" in (study / "schedule.json").read_text()


@pytest.mark.slow
def test_unpacked_runs_are_skipped_and_a_grown_plan_trains_only_the_new_runs(
        packed: tuple[str, Path, Path], tmp_path: Path) -> None:
    results_data = load_script()
    profile, exp, dest = packed
    later = tmp_path / "later"
    restored = results_data.unpack(dest, later)
    assert {(p.parent.name, p.name) for p in restored} == {
        (p.parent.name, p.name) for p in (p.parent for p in exp.glob("runs/*/seed*/summary.json"))}
    assert not list(later.glob("runs/*/seed*/init.pt"))  # networks are not in the archive
    with pytest.raises(SystemExit, match="not empty"):
        results_data.unpack(dest, later)

    grown = yaml.safe_load(Path(profile).read_text())
    grown["experiment"]["benchmarks"].append("qmacn_state")
    grown_profile = tmp_path / "grown.yaml"
    grown_profile.write_text(yaml.safe_dump(grown))
    assert experiment_cli.main(["--config", str(grown_profile), "--quick", "--no-progress", "--out",
                                str(later), "--jobs", "1"]) == 0
    trained = {p.parent.parent.name for p in later.glob("runs/*/seed*/init.pt")}
    assert trained == {"qmacn_state"}  # the restored runs were skipped, the new one trained
    for old in restored:
        original = exp / old.relative_to(later) / "summary.json"
        assert (old / "summary.json").read_bytes() == original.read_bytes()


def test_rounded_csv_keeps_integers_and_rounds_floats() -> None:
    results_data = load_script()
    text = "episode,total_reward,updates\n0,29.374932420662844,8\n1,1e-20,9\n"
    assert results_data.rounded_csv(text) == "episode,total_reward,updates\n0,29.37493,8\n1,1e-20,9\n"
