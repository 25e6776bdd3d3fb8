"""qmacn-results pack / rebuild / unpack (experiments/archive.py): the committed raw data rebuild the same
report."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from test_experiment_backends import tiny_profile

from qmacn_ros.experiments import archive, experiment_cli
from qmacn_ros.schema import ConfigError


@pytest.fixture(scope="module")
def packed(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path, Path]:
    """(profile, experiment folder, docs folder with its raw.tar.xz) of one tiny --quick experiment."""
    tmp_path = tmp_path_factory.mktemp("packed")
    profile = tiny_profile(tmp_path)
    exp = tmp_path / "exp"
    assert experiment_cli.main(["--config", profile, "--quick", "--no-progress", "--out", str(exp),
                                "--jobs", "1"]) == 0
    dest = tmp_path / "docs" / "tiny"
    assert archive.pack(exp, dest).stat().st_size > 0
    return profile, exp, dest


@pytest.mark.slow  # the packed fixture trains runs: ~10 s
def test_pack_and_rebuild_give_the_same_report(packed: tuple[str, Path, Path]) -> None:
    profile, exp, dest = packed
    tmp_path = dest.parents[1]
    (dest / "profile.yaml").write_text(Path(profile).read_text())
    # --quick shrinks the profile: rebuild from the profile as the runs saw it
    from qmacn_ros.experiments.plan import quick_profile
    from qmacn_ros.interface.profile import config_dict, load_config

    (dest / "profile.yaml").write_text(yaml.safe_dump(config_dict(quick_profile(load_config(profile)))))
    shutil.rmtree(exp / "figures")
    rebuilt = archive.rebuild(dest)
    assert rebuilt.read_text() == (exp / "results.md").read_text()
    # report.json: the same claims and verdicts; numbers to the archive's 7 significant digits
    rebuilt_tables = json.loads((dest / "report.json").read_text())["claims_tables"]
    original_tables = json.loads((exp / "report.json").read_text())["claims_tables"]
    assert rebuilt_tables.keys() == original_tables.keys()
    for name, rows in original_tables.items():
        for got, want in zip(rebuilt_tables[name], rows, strict=True):
            assert got["claim"] == want["claim"] and got["verdict"] == want["verdict"]
            if want["mean_a"] is None:   # not measured in this tiny experiment
                assert got["mean_a"] is None
            else:
                assert got["mean_a"] == pytest.approx(want["mean_a"], rel=1e-5)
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
    assert archive.experiment_folders(tmp_path / "docs") == [dest]
    written = archive.rebuild_all(tmp_path / "docs")
    assert written == [dest / "results.md", study / "results.md"]
    assert not (study / "u1" / "results.md").exists()
    # a study's schedule folder with a report of its own (a full-scale experiment) is rebuilt too
    shutil.copytree(study / "u1", study / "u2")
    (study / "u2" / "results.md").write_text("stale\n")
    assert archive.experiment_folders(tmp_path / "docs") == sorted([dest, study / "u2"])
    assert (dest / "results.md").read_text() == (exp / "results.md").read_text()
    assert "selected_updates_per_episode" in (study / "schedule.json").read_text()


@pytest.mark.slow
def test_unpacked_runs_are_skipped_and_a_grown_plan_trains_only_the_new_runs(
        packed: tuple[str, Path, Path], tmp_path: Path) -> None:
    profile, exp, dest = packed
    later = tmp_path / "later"
    restored = archive.unpack(dest, later)
    assert {(p.parent.name, p.name) for p in restored} == {
        (p.parent.name, p.name) for p in (p.parent for p in exp.glob("runs/*/seed*/summary.json"))}
    assert not list(later.glob("runs/*/seed*/init.pt"))  # networks are not in the archive
    with pytest.raises(ConfigError, match="not empty"):
        archive.unpack(dest, later)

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
    text = "episode,total_reward,updates\n0,29.374932420662844,8\n1,1e-20,9\n"
    assert archive.rounded_csv(text) == "episode,total_reward,updates\n0,29.37493,8\n1,1e-20,9\n"
