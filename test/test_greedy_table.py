"""qmacn-results greedy (experiments/greedy_table.py): per-seed greedy means, paired p over seeds, JSON
without NaN."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from qmacn_ros.experiments.results_cli import main


def write_eval(path: Path, rewards: list[float], support: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, episode_total_reward=np.array(rewards),
             episode_support_rate=np.full(len(rewards), support))


def test_table_means_and_paired_p(tmp_path, capsys):
    untrained = {0: [30.0, 32.0], 1: [31.0, 31.0], 2: [29.0, 35.0]}
    trained = {0: [40.0, 42.0], 1: [33.0, 35.0], 2: [38.0, 40.0]}
    for seed in range(3):
        write_eval(tmp_path / "runs" / "qmacn" / f"seed{seed}" / "eval_untrained.npz", untrained[seed], 0.3)
        write_eval(tmp_path / "runs" / "qmacn" / f"seed{seed}" / "eval_trained.npz", trained[seed], 0.4)
        for which in ("untrained", "trained"):  # the random walk: the same fleet before and after
            write_eval(tmp_path / "runs" / "random" / f"seed{seed}" / f"eval_{which}.npz", [34.0, 34.0], 0.36)
    (tmp_path / "runs" / "qmacn" / "seedling").mkdir()  # not a seed folder: ignored
    out = tmp_path / "greedy.json"
    assert main(["greedy", str(tmp_path), "--json", str(out)]) == 0
    table = json.loads(out.read_text())
    assert table["qmacn"]["untrained"] == [31.0, 31.0, 32.0]
    assert table["qmacn"]["trained"] == [41.0, 34.0, 39.0]
    assert table["qmacn"]["paired_p"] == pytest.approx(stats.ttest_rel([41, 34, 39], [31, 31, 32]).pvalue)
    assert table["random"]["paired_p"] is None  # no difference to test: null, not NaN, in the JSON
    printed = capsys.readouterr().out
    assert "| qmacn | 31.3 (31.0, 31.0, 32.0) | 38.0 (41.0, 34.0, 39.0) |" in printed


def test_no_runs_is_an_error(tmp_path, capsys):
    assert main(["greedy", str(tmp_path)]) == 2
    assert "no runs under" in capsys.readouterr().err
