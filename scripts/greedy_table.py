"""Greedy reward of the trained vs the untrained fleet per run of a qmacn-experiment folder.

Reads ``runs/<run>/seed<k>/eval_{untrained,trained}.npz`` (written by the trainer: the greedy fleet in the
run's own training environment) and prints a markdown table: per-seed means, the mean over seeds, and a
paired t-test over seeds (trained vs untrained, same evaluation episodes). Writes the numbers as JSON.
Usage: python scripts/greedy_table.py EXPERIMENT_DIR [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from qmacn_ros.experiments.rollout import Evaluation


def seed_means(run_dir: Path, which: str, metric: str) -> list[float]:
    """Per-seed mean of episode metric ``metric`` over the greedy evaluation episodes ``which``."""
    values = []
    seed_dirs = [p for p in run_dir.glob("seed*") if p.name[4:].isdigit()]
    for seed_dir in sorted(seed_dirs, key=lambda p: int(p.name[4:])):
        path = seed_dir / f"eval_{which}.npz"
        if path.exists():
            values.append(float(Evaluation.load(str(path)).episodes[metric].mean()))
    return values


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("experiment", type=Path)
    parser.add_argument("--json", type=Path, help="also write the table as JSON here")
    args = parser.parse_args(argv)
    runs = sorted(p for p in (args.experiment / "runs").glob("*") if p.is_dir())
    if not runs:
        print(f"no runs under {args.experiment / 'runs'}", file=sys.stderr)
        return 2
    print("| run | greedy reward untrained (per seed) | trained (per seed) | paired p | support trained |")
    print("|---|---|---|---|---|")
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
        print(f"| {run.name} | {np.mean(untrained):.1f} ({', '.join(f'{v:.1f}' for v in untrained)}) "
              f"| {np.mean(trained):.1f} ({', '.join(f'{v:.1f}' for v in trained)}) "
              f"| {'–' if np.isnan(p) else f'{p:.3f}'} | {np.mean(support):.3f} |")
    if args.json:
        args.json.write_text(json.dumps(table, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
