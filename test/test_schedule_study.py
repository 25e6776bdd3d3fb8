"""qmacn-results schedule (experiments/schedule_study.py): the table, the paired claims and the selection,
from packed archives."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from test_experiment_backends import tiny_profile

from qmacn_ros.experiments import archive, experiment_cli
from qmacn_ros.experiments import schedule_study as study_script
from qmacn_ros.experiments.aggregate import Results
from qmacn_ros.experiments.plan import experiment_plan, quick_profile
from qmacn_ros.interface.profile import config_dict, load_config
from qmacn_ros.schema import ConfigError


@pytest.mark.slow
def test_schedule_study_tables_and_selects_from_the_archives(tmp_path: Path) -> None:
    study = tmp_path / "study"
    finals = {}
    for rounds in (1, 3):
        data = yaml.safe_load(Path(tiny_profile(tmp_path)).read_text())
        # the u3 folder holds one more benchmark than the study compares: not a row of its table
        data["experiment"]["benchmarks"] = ["qmacn", "random"] + (["cmarl"] if rounds == 3 else [])
        data["training"]["updates_per_episode"] = rounds
        profile = tmp_path / f"u{rounds}.yaml"
        profile.write_text(yaml.safe_dump(data))
        exp = tmp_path / f"exp{rounds}"
        assert experiment_cli.main(["--config", str(profile), "--quick", "--no-progress", "--out", str(exp),
                                    "--jobs", "1"]) == 0
        dest = study / f"u{rounds}"
        archive.pack(exp, dest)
        project = quick_profile(load_config(profile))  # the profile as the runs saw it
        (dest / "profile.yaml").write_text(yaml.safe_dump(config_dict(project)))
        finals[rounds] = Results(exp, experiment_plan(project)).final(
            "qmacn", "total_reward", project.experiment.final_fraction)
    (study / "notes").mkdir()  # not a schedule folder: ignored

    report = study_script.build(study).read_text()
    data = json.loads((study / "schedule.json").read_text())
    assert sorted(data["schedules"]) == ["1", "3"]
    for rounds, final in finals.items():
        stored = data["schedules"][str(rounds)]["runs"]["qmacn"]["final_total_reward"]
        assert stored["values"] == pytest.approx(list(final.values), rel=1e-6)  # packed: 7 digits
        assert stored["seeds"] == list(final.keys)
        assert f"| qmacn | {rounds} |" in report
    assert finals[1].values != finals[3].values  # the schedules trained differently
    expected = max(finals, key=lambda r: finals[r].mean)
    assert data["selected_updates_per_episode"] == expected
    assert f"**{expected} update rounds per episode**" in report
    assert "qmacn final reward: 3 > 1 rounds" in report and "paired t / Wilcoxon" in report
    claims = {c["claim"]: c for c in data["claims"]}   # the claims table as data, for the findings table
    assert claims["qmacn final reward: 3 > 1 rounds"]["n_pairs"] == len(finals[1].values)
    assert "| random | 3 |" in report and "random final reward" not in report  # untrained: no schedule claim
    assert "| cmarl |" not in report and "cmarl" in data["schedules"]["3"]["runs"]

    # a comparison on reported seeds (study.yaml selects: false) names the best schedule, selects none
    (study / "study.yaml").write_text("selects: false\n")
    compared = study_script.build(study).read_text()
    data = json.loads((study / "schedule.json").read_text())
    assert data["best_updates_per_episode"] == expected and "selected_updates_per_episode" not in data
    assert "**Selected**" not in compared and "not a selection" in compared
    assert compared.split("Holm over this table")[0] == report.split("Holm over this table")[0]
    (study / "study.yaml").write_text("selects: no-thanks\n")
    with pytest.raises(ConfigError, match="selects"):
        study_script.build(study)
