"""Reading run folders, summarising over seeds (mean, 95 % t-interval) and comparing runs.

Comparisons (:func:`compare`): runs with the same seed share their training and evaluation episodes,
so two benchmarks are compared on the seeds both have, paired (paired t-test and Wilcoxon signed-rank on
the per-seed differences); without two shared seeds, unpaired (Welch, Mann-Whitney U). Effect sizes with
95 % CIs: the difference, the relative difference and the standardised effect. A table of claims is
Holm-corrected together (:func:`holm_verdicts`); a NaN p-value is "undetermined", never a pass.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from qmacn_ros.env.episode_metrics import current_names
from qmacn_ros.experiments.rollout import Evaluation
from qmacn_ros.experiments.runs import RunSpec


def read_metrics(path: Path) -> dict[str, np.ndarray]:
    """metrics.csv as column arrays (a header with the old column names is read as the current ones)."""
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return {}
    return current_names({k: np.array([float(r[k]) for r in rows]) for k in rows[0]})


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
    #: the run seed of each value (empty: unknown). Runs with the same seed share their training and
    #: evaluation episodes (derive_seed(seed, tag, i), runs.py), so values with equal keys are paired.
    keys: tuple[int, ...] = ()


def summarize(values: list[float] | np.ndarray, keys: list[int] | tuple[int, ...] | None = None) -> Summary:
    v = np.asarray(values, float)
    k = tuple(int(x) for x in keys) if keys is not None else ()
    if k and len(k) != v.size:
        raise ValueError(f"keys: expected {v.size} run seeds, got {len(k)}")
    if v.size == 0:
        return Summary(math.nan, math.nan, 0, (), ())
    hw = float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan
    return Summary(float(v.mean()), hw, int(v.size), tuple(float(x) for x in v), k)


# ------------------------------------------------------------------------------ comparisons of two runs
ALPHA = 0.05


@dataclass(frozen=True)
class Comparison:
    """Whether a > b: effect sizes with 95 % CIs and the tests (docs/training.md "Statistics").

    ``paired``: the values were paired by run seed (runs that share their episodes): paired t-test and
    Wilcoxon signed-rank on the differences; otherwise Welch's t-test and Mann-Whitney U. p-values are
    two-sided; ``p_holm`` is set by :func:`holm_verdicts` for a table of claims. NaN where undefined.
    """

    n_a: int
    n_b: int
    paired: bool
    n_pairs: int
    mean_a: float
    mean_b: float
    diff: float                      # effect: mean(a) - mean(b) (paired: mean of the differences)
    diff_ci: tuple[float, float]     # its 95 % t-interval
    rel_pct: float                   # 100 diff / |mean(b)|
    rel_ci: tuple[float, float]      # diff_ci / |mean(b)| (mean(b) taken as fixed), %
    std_effect: float                # Cohen's d_z (paired) or Hedges-free Cohen's d (pooled sd), unpaired
    std_ci: tuple[float, float]      # 95 % CI of d_z from the noncentral t (paired); nan unpaired
    p_t: float                       # paired t or Welch
    p_rank: float                    # Wilcoxon signed-rank or Mann-Whitney U
    p_holm: float = math.nan
    verdict: str = "undetermined"

    @property
    def test(self) -> str:
        return "paired t / Wilcoxon" if self.paired else "Welch t / Mann-Whitney"


_NAN2 = (math.nan, math.nan)


def _t_interval(mean: float, se: float, df: float) -> tuple[float, float]:
    if not (math.isfinite(se) and df > 0) or se == 0.0:
        return _NAN2
    h = float(stats.t.ppf(0.975, df)) * se
    return (mean - h, mean + h)


_NCT_MAX_T = 30.0


def _dz_interval(dz: float, n: int) -> tuple[float, float]:
    """95 % CI of d_z = mean/sd of n differences: invert the noncentral t of t = d_z sqrt(n); for t > 30,
    the large-sample interval d_z +- 1.96 sqrt(1/n + d_z^2 / (2 (n - 1)))."""
    from scipy import optimize

    if not (math.isfinite(dz) and n >= 2):
        return _NAN2
    if dz < 0:   # symmetry of the noncentral t (its cdf is unstable far in the left tail)
        lo, hi = _dz_interval(-dz, n)
        return (-hi, -lo)
    t, df, root_n = dz * math.sqrt(n), n - 1, math.sqrt(n)
    if t > _NCT_MAX_T:   # far beyond any test's threshold: the large-sample interval (the nct is slow there)
        se = math.sqrt(1.0 / n + dz * dz / (2.0 * df))
        return (dz - 1.959963984540054 * se, dz + 1.959963984540054 * se)

    def solve(q: float) -> float:
        f = lambda nc: float(stats.nct.cdf(t, df, nc)) - q  # noqa: E731
        # the cdf can be NaN far in the tails (e.g. near nc = -9.3 at t = 4.69, df 4): bracket the root
        # by the nearest ends where it is finite and of the right sign, so that the solver stays inside
        lower = next((a for a in (0.0, -1.0, -2.0, -4.0, -7.0, -10.0) if f(a) > 0), math.nan)
        upper = next((b for b in (t + 2.0, t + 4.0, t + 7.0, 2.0 * t + 10.0) if f(b) < 0), math.nan)
        try:
            return float(optimize.brentq(f, lower, upper)) / root_n
        except ValueError:   # NaN from the cdf: no interval rather than a wrong one
            return math.nan

    return (solve(0.975), solve(0.025))


def _pvalue(fn, *args, **kwargs) -> float:
    try:
        p = float(fn(*args, **kwargs).pvalue)
    except ValueError:   # e.g. Wilcoxon with every difference zero
        return math.nan
    return p if math.isfinite(p) else math.nan


def compare(a: Summary, b: Summary) -> Comparison:
    """a vs b. Paired on the run seeds both have (at least two), otherwise unpaired on all values."""
    common = sorted(set(a.keys) & set(b.keys)) if a.keys and b.keys else []
    mean_a, mean_b = (a.mean if a.n else math.nan), (b.mean if b.n else math.nan)
    if len(common) >= 2:
        va = dict(zip(a.keys, a.values, strict=True))
        vb = dict(zip(b.keys, b.values, strict=True))
        d = np.array([va[k] - vb[k] for k in common])
        n = d.size
        diff, sd = float(d.mean()), float(d.std(ddof=1))
        ci = _t_interval(diff, sd / math.sqrt(n), n - 1)
        dz = diff / sd if sd > 0 else math.nan
        std_ci = _dz_interval(dz, n)
        p_t = math.nan if sd == 0 else _pvalue(stats.ttest_1samp, d, 0.0)
        p_rank = _pvalue(stats.wilcoxon, d) if np.any(d != 0) else math.nan
        ref = float(np.mean([vb[k] for k in common]))
        paired, n_pairs = True, n
    else:
        xa, xb = np.asarray(a.values, float), np.asarray(b.values, float)
        diff = mean_a - mean_b if xa.size and xb.size else math.nan
        ci, dz, std_ci, p_t, p_rank = _NAN2, math.nan, _NAN2, math.nan, math.nan
        if xa.size >= 2 and xb.size >= 2:
            va_, vb_ = xa.var(ddof=1), xb.var(ddof=1)
            se = math.sqrt(va_ / xa.size + vb_ / xb.size)
            if se > 0:
                df = se**4 / ((va_ / xa.size) ** 2 / (xa.size - 1) + (vb_ / xb.size) ** 2 / (xb.size - 1))
                ci = _t_interval(diff, se, df)
                pooled = math.sqrt(((xa.size - 1) * va_ + (xb.size - 1) * vb_) / (xa.size + xb.size - 2))
                dz = diff / pooled if pooled > 0 else math.nan
                p_t = _pvalue(stats.ttest_ind, xa, xb, equal_var=False)
                p_rank = _pvalue(stats.mannwhitneyu, xa, xb, alternative="two-sided")
        ref, paired, n_pairs = mean_b, False, 0
    scale = abs(ref) if math.isfinite(ref) and ref != 0 else math.nan
    rel = 100.0 * diff / scale if math.isfinite(scale) else math.nan
    rel_ci = tuple(100.0 * c / scale for c in ci) if math.isfinite(scale) else _NAN2
    return Comparison(a.n, b.n, paired, n_pairs, mean_a, mean_b, diff, ci, rel, rel_ci, dz, std_ci,
                      p_t, p_rank)


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values; NaN entries stay NaN and do not count in the family size."""
    p = np.asarray(pvalues, float)
    out = np.full(p.size, math.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    running = 0.0
    for rank, i in enumerate(ok[np.argsort(p[ok], kind="stable")]):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


def decide(c: Comparison, p_adjusted: float, alpha: float = ALPHA) -> str:
    """One verdict for "a > b": holds (significantly greater), does not hold (significantly smaller),
    undetermined (neither, or a NaN anywhere it matters: no data, one run, zero variance)."""
    if not (math.isfinite(p_adjusted) and math.isfinite(c.diff)):
        return "undetermined"
    if p_adjusted < alpha:
        return "holds" if c.diff > 0 else "does not hold"
    return "undetermined"


def holm_verdicts(comparisons: list[Comparison], alpha: float = ALPHA) -> list[Comparison]:
    """The claims of one table: Holm-adjust their t-test p-values together, then one verdict each."""
    import dataclasses

    adjusted = holm([c.p_t for c in comparisons])
    return [dataclasses.replace(c, p_holm=p, verdict=decide(c, p, alpha))
            for c, p in zip(comparisons, adjusted, strict=True)]


def band(curves: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95 % band (lower, upper) of equally long curves over seeds."""
    n = min(len(c) for c in curves)
    arr = np.stack([c[:n] for c in curves])
    mean = arr.mean(0)
    if len(curves) < 2:
        return mean, mean, mean
    hw = stats.t.ppf(0.975, len(curves) - 1) * arr.std(0, ddof=1) / math.sqrt(len(curves))
    return mean, mean - hw, mean + hw


#: evaluations a run folder may hold (eval_LABEL.npz): in the profile's inference noise (paper regime),
#: in the strong dual regime (docs/environment.md "Noise regimes"), ideal env trained / untrained
EVAL_LABELS = ("noisy", "noisy_strong", "trained", "untrained")


class Results:
    """All finished runs of an experiment folder, grouped by run name."""

    def __init__(self, root: Path, specs: list[RunSpec]) -> None:
        self.root = root
        self.metrics: dict[str, list[dict[str, np.ndarray]]] = {}
        self.evals: dict[str, dict[str, list[Evaluation]]] = {}
        self.summaries: dict[str, list[dict]] = {}
        self.seeds: dict[str, list[int]] = {}
        self.eval_seeds: dict[str, dict[str, list[int]]] = {}
        import json

        for spec in specs:
            d = spec.directory(root)
            if not (d / "summary.json").exists():
                continue
            self.metrics.setdefault(spec.name, []).append(read_metrics(d / "metrics.csv"))
            self.seeds.setdefault(spec.name, []).append(int(spec.seed))
            self.summaries.setdefault(spec.name, []).append(json.loads((d / "summary.json").read_text()))
            ev = self.evals.setdefault(spec.name, {})
            for label in EVAL_LABELS:
                path = d / f"eval_{label}.npz"
                if path.exists():
                    ev.setdefault(label, []).append(Evaluation.load(str(path)))
                    self.eval_seeds.setdefault(spec.name, {}).setdefault(label, []).append(int(spec.seed))

    def names(self) -> list[str]:
        return list(self.metrics)

    def final(self, name: str, column: str, fraction: float) -> Summary:
        """Per-seed mean of ``column`` over the last ``fraction`` of the episodes, summarised."""
        values = []
        for m in self.metrics.get(name, []):
            x = m[column]
            k = max(1, round(len(x) * fraction))
            values.append(float(x[-k:].mean()))
        return summarize(values, self.seeds.get(name, [])[:len(values)] or None)

    def eval_value(self, name: str, label: str, key: str) -> Summary:
        """Per-seed mean over evaluation episodes of ``key`` (episode metric), summarised, keyed by seed."""
        evals = self.evals.get(name, {}).get(label, [])
        keys = self.eval_seeds.get(name, {}).get(label) or None
        return summarize([float(e.episodes[key].mean()) for e in evals], keys)
