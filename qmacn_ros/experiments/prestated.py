"""Pre-stated claims of an experiment (``claims.yaml`` beside its profile) and their verdicts.

A claims file is written and committed before the experiment's runs start (issue 28; docs/training.md
"Statistics"). Each claim compares two benchmarks on one metric over the seeds both finished, paired by
seed (runs with one seed share their training and evaluation episodes):

* ``superiority`` ("a > b"): paired t-test and exact Wilcoxon signed-rank test on d = a - b, two-sided,
  each Holm-corrected within the claim's family; **holds** when both corrected p < alpha and mean(d) > 0,
  **reversed** when both < alpha and mean(d) < 0, **undetermined** otherwise.
* ``equivalence`` ("|a - b| < delta", delta = margin_pct % of mean(b)): TOST, the larger of two one-sided
  paired t-tests against -delta and +delta, and the same with two one-sided exact Wilcoxon tests on
  d + delta and d - delta; Holm within the family; **equivalent** when both corrected p < alpha, **not
  shown** otherwise.

With ``decision: t`` in the claims file (for few seeds: with 5 pairs the smallest exact two-sided Wilcoxon
p is 1/16, so a rule that needs both tests could never decide) the verdict rests on the t-tests alone and
the Wilcoxon p-values are reported beside them as a check.

A family is the set of claims stated for it: a claim that cannot be tested yet (its runs unfinished) counts
with p = 1 in its family's correction, so partial results are never corrected over a smaller family.

The Wilcoxon test is exact (the null distribution of the signed-rank sum enumerated) unless d has zeros or
tied magnitudes; then the normal approximation with continuity correction, and the result says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from scipy import stats

from qmacn_ros.experiments.aggregate import Results, Summary, holm
from qmacn_ros.interface.benchmarks import BENCHMARK_NAMES
from qmacn_ros.schema import ConfigError, bounded, build, load_yaml

CLAIMS_FILE = "claims.yaml"

Metric = Literal["final_total_reward", "greedy_support", "noisy_support"]
TestKind = Literal["superiority", "equivalence"]
#: which corrected p-values decide a verdict: the t-test and the Wilcoxon test (default), or the t-test alone
Decision = Literal["t_and_rank", "t"]
BenchmarkName = Literal[BENCHMARK_NAMES]  # type: ignore[valid-type]
#: what each metric reads from an experiment's results (Results.final / Results.eval_value)
METRIC_TEXT: dict[str, str] = {
    "final_total_reward": "final total reward (mean of the last training episodes)",
    "greedy_support": "greedy support rate in the training env (trained fleet)",
    "noisy_support": "greedy support rate in the profile's inference-noise env",
}


@dataclass(frozen=True)
class ClaimSpec:
    """One pre-stated claim: ``a`` against ``b`` on ``metric`` by ``test``, corrected within ``family``."""

    id: str
    family: str
    question: str
    test: TestKind
    metric: Metric
    a: BenchmarkName
    b: BenchmarkName

    def __post_init__(self) -> None:
        if self.a == self.b:
            raise ConfigError("b", f"compares {self.a} with itself")


@dataclass(frozen=True)
class ClaimsConfig:
    """A claims file: the significance level, the equivalence margin and the claims."""

    claims: tuple[ClaimSpec, ...]
    alpha: float = bounded(0.05, gt=0.0, lt=1.0)
    margin_pct: float = bounded(10.0, gt=0.0, lt=100.0, doc="equivalence margin, % of mean(b)")
    decision: Decision = "t_and_rank"

    def __post_init__(self) -> None:
        if not self.claims:
            raise ConfigError("claims", "must state at least one claim")
        ids = [c.id for c in self.claims]
        twice = sorted({i for i in ids if ids.count(i) > 1})
        if twice:
            raise ConfigError("claims", f"claim id {twice[0]!r} is used twice")

    @property
    def families(self) -> list[str]:
        """The families in the order of their first claim."""
        return list(dict.fromkeys(c.family for c in self.claims))


def load_claims(path: str | Path) -> ClaimsConfig:
    """Load and validate a claims file; errors are ConfigError naming the dotted key."""
    return build(ClaimsConfig, load_yaml(path), "")


# ------------------------------------------------------------------------------------------ the tests
@dataclass(frozen=True)
class RankTest:
    pvalue: float
    exact: bool


def signed_rank(d: np.ndarray, alternative: str = "two-sided") -> RankTest:
    """Wilcoxon signed-rank test of the differences ``d`` against 0: exact without zeros and ties."""
    d = np.asarray(d, float)
    if d.size == 0 or not np.any(d != 0):
        return RankTest(math.nan, False)
    exact = bool(np.all(d != 0) and np.unique(np.abs(d)).size == d.size)
    method = "exact" if exact else "approx"
    kwargs = {} if exact else {"correction": True, "zero_method": "wilcox"}
    try:
        p = float(stats.wilcoxon(d, alternative=alternative, method=method, **kwargs).pvalue)
    except ValueError:
        return RankTest(math.nan, exact)
    return RankTest(p if math.isfinite(p) else math.nan, exact)


def t_pvalue(d: np.ndarray, popmean: float = 0.0, alternative: str = "two-sided") -> float:
    """One-sample t-test p-value of ``d`` against ``popmean``; NaN for fewer than 2 values or zero spread."""
    d = np.asarray(d, float)
    if d.size < 2 or float(d.std(ddof=1)) == 0.0:
        return math.nan
    return float(stats.ttest_1samp(d, popmean, alternative=alternative).pvalue)


def t_interval(d: np.ndarray, level: float) -> tuple[float, float]:
    """The ``level`` t-interval of mean(d); NaN for fewer than 2 values."""
    d = np.asarray(d, float)
    if d.size < 2:
        return (math.nan, math.nan)
    h = float(stats.t.ppf(0.5 + level / 2, d.size - 1)) * float(d.std(ddof=1)) / math.sqrt(d.size)
    return (float(d.mean()) - h, float(d.mean()) + h)


@dataclass(frozen=True)
class ClaimResult:
    """A claim's data, tests and verdict (p_* before, p_*_holm after the family's correction)."""

    spec: ClaimSpec
    n_pairs: int
    mean_a: float
    mean_b: float
    diff: float
    diff_ci: tuple[float, float]   # 95 % (superiority) or 90 % (equivalence: the TOST interval)
    delta: float                   # equivalence margin in the metric's units (NaN for superiority)
    p_t: float
    p_rank: float
    rank_exact: bool
    p_t_holm: float = math.nan
    p_rank_holm: float = math.nan
    verdict: str = "undetermined"

    @property
    def rel_pct(self) -> float:
        return 100.0 * self.diff / abs(self.mean_b) if self.mean_b else math.nan

    @property
    def rel_ci(self) -> tuple[float, float]:
        scale = abs(self.mean_b) if self.mean_b else math.nan
        return (100.0 * self.diff_ci[0] / scale, 100.0 * self.diff_ci[1] / scale)


def paired(a: Summary, b: Summary) -> tuple[np.ndarray, np.ndarray]:
    """The values of ``a`` and ``b`` on the seeds both have, in seed order."""
    va, vb = dict(zip(a.keys, a.values, strict=True)), dict(zip(b.keys, b.values, strict=True))
    common = sorted(set(va) & set(vb))
    return np.array([va[k] for k in common], float), np.array([vb[k] for k in common], float)


def claim_result(spec: ClaimSpec, a: Summary, b: Summary, margin_pct: float) -> ClaimResult:
    """The uncorrected tests of one claim on the paired values of ``a`` and ``b``."""
    xa, xb = paired(a, b)
    d = xa - xb
    mean_a, mean_b = (float(xa.mean()), float(xb.mean())) if d.size else (math.nan, math.nan)
    diff = float(d.mean()) if d.size else math.nan
    if spec.test == "superiority":
        rank = signed_rank(d)
        return ClaimResult(spec, d.size, mean_a, mean_b, diff, t_interval(d, 0.95), math.nan, t_pvalue(d),
                           rank.pvalue, rank.exact)
    delta = margin_pct / 100.0 * abs(mean_b) if d.size else math.nan
    p_t = max(t_pvalue(d, -delta, "greater"), t_pvalue(d, delta, "less")) if d.size else math.nan
    lower, upper = signed_rank(d + delta, "greater"), signed_rank(d - delta, "less")
    return ClaimResult(spec, d.size, mean_a, mean_b, diff, t_interval(d, 0.90), delta, p_t,
                       max(lower.pvalue, upper.pvalue), lower.exact and upper.exact)


def verdict(result: ClaimResult, alpha: float, decision: Decision = "t_and_rank") -> str:
    """The verdict of a corrected claim under the rule of the module docstring."""
    deciding = (result.p_t_holm,) if decision == "t" else (result.p_t_holm, result.p_rank_holm)
    both = all(math.isfinite(p) and p < alpha for p in deciding)
    if result.spec.test == "equivalence":
        return "equivalent" if both else "not shown"
    if not both or not math.isfinite(result.diff) or result.diff == 0:
        return "undetermined"
    return "holds" if result.diff > 0 else "reversed"


def _family_holm(pvalues: list[float]) -> list[float]:
    """Holm over the whole pre-stated family: a claim without a p-value (no runs yet, zero spread) counts
    as p = 1, so that a family is never corrected over fewer claims than were stated; it stays NaN."""
    adjusted = holm([p if math.isfinite(p) else 1.0 for p in pvalues])
    return [a if math.isfinite(p) else math.nan for p, a in zip(pvalues, adjusted, strict=True)]


def decide(results: Sequence[ClaimResult], alpha: float, decision: Decision = "t_and_rank"
           ) -> list[ClaimResult]:
    """Holm-correct the t and the rank p-values within each family, then one verdict per claim."""
    import dataclasses

    out = list(results)
    for family in dict.fromkeys(r.spec.family for r in results):
        idx = [i for i, r in enumerate(out) if r.spec.family == family]
        t_adj = _family_holm([out[i].p_t for i in idx])
        r_adj = _family_holm([out[i].p_rank for i in idx])
        for i, pt, pr in zip(idx, t_adj, r_adj, strict=True):
            corrected = dataclasses.replace(out[i], p_t_holm=pt, p_rank_holm=pr)
            out[i] = dataclasses.replace(corrected, verdict=verdict(corrected, alpha, decision))
    return out


def metric_summary(results: Results, name: str, metric: str, final_fraction: float,
                   noise_label: str = "noisy") -> Summary:
    """Per-seed values of ``metric`` for benchmark ``name`` (see :data:`METRIC_TEXT`)."""
    if metric == "final_total_reward":
        return results.final(name, "total_reward", final_fraction)
    label = "trained" if metric == "greedy_support" else noise_label
    return results.eval_value(name, label, "mean_support_rate")


def evaluate(config: ClaimsConfig, results: Results, final_fraction: float) -> list[ClaimResult]:
    """Every claim of ``config`` tested on ``results`` and decided."""
    tested = [claim_result(c, metric_summary(results, c.a, c.metric, final_fraction),
                         metric_summary(results, c.b, c.metric, final_fraction), config.margin_pct)
              for c in config.claims]
    return decide(tested, config.alpha, config.decision)


__all__ = [
    "CLAIMS_FILE",
    "ClaimResult",
    "ClaimSpec",
    "ClaimsConfig",
    "Decision",
    "claim_result",
    "decide",
    "evaluate",
    "load_claims",
    "metric_summary",
    "paired",
    "signed_rank",
    "t_interval",
    "t_pvalue",
    "verdict",
]
