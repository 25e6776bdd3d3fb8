"""write_report on a synthetic experiment folder: paired claims, the strong-regime table, the ceilings."""

from __future__ import annotations

import json

import numpy as np
import pytest

from qmacn_ros.experiments.report import write_report
from qmacn_ros.experiments.rollout import Evaluation
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.interface.profile import load_config
from qmacn_ros.schema import replace

pytestmark = pytest.mark.slow  # write_report draws every figure: ~7 s a test

COLUMNS = ("total_reward", "support_rate", "total_qos", "overlap", "energy_avg_j", "energy_final_j",
           "epsilon", "critic_loss", "actor_loss", "updates")


def _run(root, name: str, seed: int, level: float, strong_support: float) -> RunSpec:
    spec = RunSpec(name, "qmacn", "none", seed, 20)
    d = spec.directory(root)
    d.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    rows = [",".join(COLUMNS)] + [",".join(f"{level + 0.01 * rng.random():.6f}" for _ in COLUMNS)
                                  for _ in range(20)]
    (d / "metrics.csv").write_text("\n".join(rows) + "\n")
    (d / "summary.json").write_text(json.dumps({"parameters": {"actor": 144, "critic": 1200}}))
    for label, support in (("noisy", level), ("noisy_strong", strong_support), ("trained", level),
                           ("untrained", level)):
        episodes = {k: np.full(4, support) + 0.001 * rng.random(4)
                    for k in ("support_rate", "total_qos", "energy_avg_j", "energy_final_j")}
        curves = {k: np.full(6, support) for k in ("support_rate", "total_qos", "energy_total_j")}
        Evaluation(curves, episodes).save(str(d / f"eval_{label}.npz"))
    return spec


def test_report_has_the_strong_table_paired_claims_and_the_tiling(tmp_path):
    project = load_config("config/default.yaml")
    project = replace(project, "", experiment=replace(project.experiment, "experiment", inference_episodes=4,
                                                      benchmarks=["qmacn", "qmacn_dual_strong",
                                                                  "qmacn_mlp_critic"]))
    specs = []
    for seed in (0, 1, 2):
        specs.append(_run(tmp_path, "qmacn", seed, 0.3 + 0.05 * seed, 0.2 + 0.05 * seed))
        specs.append(_run(tmp_path, "qmacn_dual_strong", seed, 0.3 + 0.05 * seed, 0.3 + 0.05 * seed))
        specs.append(_run(tmp_path, "qmacn_mlp_critic", seed, 0.3 + 0.05 * seed, 0.3 + 0.05 * seed))
    text = write_report(project, specs, tmp_path).read_text()
    assert "## Table inference, strong noise regime" in text
    row = next(line for line in text.splitlines()
               if line.startswith("| in the strong dual-noise env, QMACN w/ strong dual noise"))
    assert "**holds**" in row and "paired t / Wilcoxon, 3 pairs" in row      # +0.1 on every seed
    # a control trains in the ideal env: not a robustness claim (only the noise-trained variants are)
    lines = text.splitlines()
    assert not any(line.startswith("| in the strong dual-noise env, QMACN actors") for line in lines)
    assert "best user-blind tiling" in text and "static k-means placement" in text


def test_report_writes_its_claims_tables_and_the_prestated_claims_as_json(tmp_path):
    from qmacn_ros.experiments.prestated import ClaimsConfig
    from qmacn_ros.schema import build

    project = load_config("config/default.yaml")
    project = replace(project, "", experiment=replace(project.experiment, "experiment", inference_episodes=4,
                                                      benchmarks=["qmacn", "cmarl"], static_placement=False))
    specs = []
    for seed in range(8):
        specs.append(_run(tmp_path, "qmacn", seed, 0.5 + 0.01 * seed, 0.2))
        specs.append(_run(tmp_path, "cmarl", seed, 0.3 + 0.013 * seed, 0.2))
    prestated = build(ClaimsConfig, {"claims": [
        {"id": "qc", "family": "main", "question": "QMACN > CMARL?", "test": "superiority",
         "metric": "final_total_reward", "a": "qmacn", "b": "cmarl"}]})
    text = write_report(project, specs, tmp_path, prestated).read_text()
    assert "## Pre-stated claims" in text and "| `qc` |" in text
    tables = json.loads((tmp_path / "report.json").read_text())["claims_tables"]
    first = tables["paper"][0]
    assert first["claim"].startswith("QMACN (ideal) reaches a higher final total reward than CMARL")
    assert first["verdict"] == "holds" and first["n_pairs"] == 8 and first["diff"] > 0
    claims = json.loads((tmp_path / "claims.json").read_text())["claims"]
    assert claims[0]["id"] == "qc" and claims[0]["verdict"] == "holds"
    assert claims[0]["diff"] == first["diff"]          # the same paired data, whichever table
