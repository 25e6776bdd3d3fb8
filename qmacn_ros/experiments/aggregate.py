"""Reading run folders and summarising over seeds (mean, 95 % t-interval)."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from qmacn_ros.experiments.rollout import Evaluation
from qmacn_ros.experiments.runs import RunSpec


def read_metrics(path: Path) -> dict[str, np.ndarray]:
    """metrics.csv as column arrays."""
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return {}
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average; the first points average what is there."""
    c = np.cumsum(np.insert(np.asarray(x, float), 0, 0.0))
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


@dataclass(frozen=True)
class Summary:
    mean: float
    half_width: float  # 95 % t-interval half width; nan for a single seed
    n: int
    values: tuple[float, ...]


def summarize(values: list[float] | np.ndarray) -> Summary:
    v = np.asarray(values, float)
    if v.size == 0:
        return Summary(math.nan, math.nan, 0, ())
    hw = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
    return Summary(float(v.mean()), hw, int(v.size), tuple(float(x) for x in v))


def band(curves: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95 % band (lower, upper) of equally long curves over seeds."""
    n = min(len(c) for c in curves)
    arr = np.stack([c[:n] for c in curves])
    mean = arr.mean(0)
    if len(curves) < 2:
        return mean, mean, mean
    hw = stats.t.ppf(0.975, len(curves) - 1) * arr.std(0, ddof=1) / math.sqrt(len(curves))
    return mean, mean - hw, mean + hw


class Results:
    """All finished runs of an experiment folder, grouped by run name."""

    def __init__(self, root: Path, specs: list[RunSpec]) -> None:
        self.root = root
        self.metrics: dict[str, list[dict[str, np.ndarray]]] = {}
        self.evals: dict[str, dict[str, list[Evaluation]]] = {}
        self.summaries: dict[str, list[dict]] = {}
        import json

        for spec in specs:
            d = spec.directory(root)
            if not (d / "summary.json").exists():
                continue
            self.metrics.setdefault(spec.name, []).append(read_metrics(d / "metrics.csv"))
            self.summaries.setdefault(spec.name, []).append(json.loads((d / "summary.json").read_text()))
            ev = self.evals.setdefault(spec.name, {})
            for label in ("noisy", "trained", "untrained"):
                path = d / f"eval_{label}.npz"
                if path.exists():
                    ev.setdefault(label, []).append(Evaluation.load(str(path)))

    def names(self) -> list[str]:
        return list(self.metrics)

    def final(self, name: str, column: str, fraction: float) -> Summary:
        """Per-seed mean of ``column`` over the last ``fraction`` of the episodes, summarised."""
        values = []
        for m in self.metrics.get(name, []):
            x = m[column]
            k = max(1, round(len(x) * fraction))
            values.append(float(x[-k:].mean()))
        return summarize(values)

    def eval_value(self, name: str, label: str, key: str) -> Summary:
        """Per-seed mean over evaluation episodes of ``key`` (episode metric), summarised."""
        return summarize([float(e.episodes[key].mean()) for e in self.evals.get(name, {}).get(label, [])])
