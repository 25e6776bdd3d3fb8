"""The pre-stated claims' section of an experiment report and its machine-readable form (claims.json)."""

from __future__ import annotations

import math
from typing import Any

from qmacn_ros.experiments.prestated import METRIC_TEXT, ClaimResult, ClaimsConfig
from qmacn_ros.interface.benchmarks import LABELS

CLAIMS_JSON = "claims.json"


def _num(x: float, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}g}"


def _interval(ci: tuple[float, float], unit: str = "") -> str:
    lo, hi = ci
    return "" if not (math.isfinite(lo) and math.isfinite(hi)) else f" [{lo:.3g}, {hi:.3g}]{unit}"


def _p(p: float, holm: float) -> str:
    return f"{_num(p)} / {_num(holm)}"


def claim_row(r: ClaimResult) -> str:
    """One row of a family's table."""
    s = r.spec
    rel = "n/a" if not math.isfinite(r.rel_pct) else f"{r.rel_pct:+.1f} %{_interval(r.rel_ci, ' %')}"
    margin = f" (±{_num(r.delta)})" if s.test == "equivalence" else ""
    rank = "exact" if r.rank_exact else "normal approx."
    pair = f"{LABELS.get(s.a, s.a)} vs {LABELS.get(s.b, s.b)}"
    return (f"| `{s.id}` | {s.question} | {pair} | {s.test}{margin} | {r.n_pairs} | "
            f"{_num(r.mean_a)} vs {_num(r.mean_b)} | {_num(r.diff)}{_interval(r.diff_ci)} | {rel} | "
            f"{_p(r.p_t, r.p_t_holm)} | {_p(r.p_rank, r.p_rank_holm)} ({rank}) | **{r.verdict}** |")


HEADER = [
    "| id | question | a vs b | test | pairs | a vs b (means) | a − b [CI] | relative [CI] | t: p / Holm | "
    "Wilcoxon: p / Holm | verdict |",
    "|---|---|---|---|---|---|---|---|---|---|---|",
]


def section(config: ClaimsConfig, results: list[ClaimResult]) -> list[str]:
    """Markdown lines: the rule, then one table per family."""
    metrics = sorted({r.spec.metric for r in results})
    if config.decision == "t":
        rule = ("Paired by seed. **superiority** (a > b): paired t-test, two-sided, Holm-corrected within "
                f"the family; *holds* when the corrected p < {config.alpha:g} and a > b, *reversed* when it "
                "is and a < b, else *undetermined*; CI 95 %. **equivalence**: TOST with the margin "
                f"±{config.margin_pct:g} % of b's mean (in the test column, in the metric's units), the "
                "larger one-sided t p, Holm within the family; *equivalent* when the corrected p < alpha, "
                "else *not shown*; CI 90 % (the TOST interval). The verdicts rest on the t-tests alone "
                "(claims.yaml `decision: t`): the Wilcoxon signed-rank p-values beside them are a check "
                "(with 5 pairs the smallest exact two-sided one is 0.0625). ")
    else:
        rule = ("Paired by seed. **superiority** (a > b): paired t-test and Wilcoxon signed-rank test, "
                "two-sided, each Holm-corrected within the family; *holds* when both corrected p < "
                f"{config.alpha:g} and a > b, *reversed* when both are and a < b, else *undetermined*; "
                f"CI 95 %. **equivalence**: TOST with the margin ±{config.margin_pct:g} % of b's mean (in "
                "the test column, in the metric's units), the larger one-sided p of the t and of the "
                "Wilcoxon tests, Holm within the family; *equivalent* when both corrected p < alpha, else "
                "*not shown*; CI 90 % (the TOST interval). ")
    lines = [
        "## Pre-stated claims (claims.yaml, committed before the runs)",
        "",
        rule + "A claim whose runs have not finished counts with p = 1 in its family's correction (the "
        "family is the set stated).",
        "",
        "Metrics: " + "; ".join(f"{m}: {METRIC_TEXT[m]}" for m in metrics) + ".",
    ]
    for family in config.families:
        rows = [r for r in results if r.spec.family == family]
        lines += ["", f"### Family `{family}` ({len(rows)} claims, Holm over them)", "", *HEADER,
                  *(claim_row(r) for r in rows)]
    return lines


def _plain(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, tuple):
        return [_plain(v) for v in x]
    return x


def to_json(config: ClaimsConfig, results: list[ClaimResult]) -> dict[str, Any]:
    """claims.json: every claim's inputs, tests and verdict (NaN as null)."""
    claims = []
    for r in results:
        s = r.spec
        claims.append({
            "id": s.id, "family": s.family, "question": s.question, "test": s.test, "metric": s.metric,
            "a": s.a, "b": s.b, "n_pairs": r.n_pairs, "mean_a": _plain(r.mean_a), "mean_b": _plain(r.mean_b),
            "diff": _plain(r.diff), "diff_ci": _plain(r.diff_ci), "ci_level": 0.9 if s.test == "equivalence"
            else 0.95, "rel_pct": _plain(r.rel_pct), "rel_ci": _plain(r.rel_ci), "delta": _plain(r.delta),
            "p_t": _plain(r.p_t), "p_t_holm": _plain(r.p_t_holm), "p_rank": _plain(r.p_rank),
            "p_rank_holm": _plain(r.p_rank_holm), "rank_exact": r.rank_exact, "verdict": r.verdict,
        })
    decision = {} if config.decision == "t_and_rank" else {"decision": config.decision}  # older files: none
    return {"alpha": config.alpha, "margin_pct": config.margin_pct, **decision, "claims": claims}


__all__ = ["CLAIMS_JSON", "claim_row", "section", "to_json"]
