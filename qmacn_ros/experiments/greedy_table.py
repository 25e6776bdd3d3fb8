"""Greedy reward of the trained vs the untrained fleet per run of a qmacn-experiment folder.

Reads ``runs/<run>/seed<k>/eval_{untrained,trained}.npz`` (written by the trainer: the greedy fleet in the
run's own training environment) and prints a markdown table: per-seed means, the mean over seeds, and a
paired t-test over seeds (trained vs untrained, same evaluation episodes); the numbers also as plain data.
Usage: qmacn-results greedy EXPERIMENT_DIR [--json OUT.json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy import stats

from qmacn_ros.experiments.rollout import Evaluation
from qmacn_ros.schema import ConfigError


def seed_means(run_dir: Path, which: str, metric: str) -> list[float]:
    """Per-seed mean of episode metric ``metric`` over the greedy evaluation episodes ``which``."""
    values = []
    seed_dirs = [p for p in run_dir.glob("seed*") if p.name[4:].isdigit()]
    for seed_dir in sorted(seed_dirs, key=lambda p: int(p.name[4:])):
        path = seed_dir / f"eval_{which}.npz"
        if path.exists():
            values.append(float(Evaluation.load(str(path)).episodes[metric].mean()))
    return values


def greedy_table(experiment: Path) -> tuple[list[str], dict[str, dict]]:
    """Markdown lines and plain data (JSON-ready: NaN as None) of every run folder under experiment/runs.

    A run without one trained evaluation per untrained one is left out (with a note on stderr)."""
    runs = sorted(p for p in (experiment / "runs").glob("*") if p.is_dir())
    if not runs:
        raise ConfigError("", f"no runs under {experiment / 'runs'}")
    lines = ["| run | greedy reward untrained (per seed) | trained (per seed) | paired p | support trained |",
             "|---|---|---|---|---|"]
    table = {}
    for run in runs:
        untrained = seed_means(run, "untrained", "total_reward")
        trained = seed_means(run, "trained", "total_reward")
        support = seed_means(run, "trained", "mean_support_rate")
        if not trained or len(trained) != len(untrained):
            print(f"skipped {run.name}: {len(untrained)} untrained and {len(trained)} trained evaluations",
                  file=sys.stderr)
            continue
        differs = len(trained) > 1 and not np.allclose(trained, untrained)
        p = float(stats.ttest_rel(trained, untrained).pvalue) if differs else float("nan")
        table[run.name] = {"untrained": untrained, "trained": trained,
                           "paired_p": None if np.isnan(p) else p, "support_trained": support}
        lines.append(f"| {run.name} | {np.mean(untrained):.1f} ({', '.join(f'{v:.1f}' for v in untrained)}) "
                     f"| {np.mean(trained):.1f} ({', '.join(f'{v:.1f}' for v in trained)}) "
                     f"| {'–' if np.isnan(p) else f'{p:.3f}'} | {np.mean(support):.3f} |")
    return lines, table
