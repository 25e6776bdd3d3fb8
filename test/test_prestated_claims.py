"""Pre-stated claims (experiments/prestated.py): the tests against independently derived p-values, Holm per
family, the verdict rule, the claims file's validation and the report section."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from test_report_strong import _run

from qmacn_ros.experiments.aggregate import Results, summarize
from qmacn_ros.experiments.prestated import (
    ClaimsConfig,
    ClaimSpec,
    claim_result,
    decide,
    evaluate,
    load_claims,
    signed_rank,
)
from qmacn_ros.experiments.prestated_report import section, to_json
from qmacn_ros.schema import ConfigError, build

ROOT = Path(__file__).resolve().parents[1]


def brute_force_signed_rank(d: np.ndarray, alternative: str) -> float:
    """The exact signed-rank p-value by enumerating all 2^n sign patterns of the ranks (no ties)."""
    ranks = stats.rankdata(np.abs(d))
    observed = ranks[d > 0].sum()
    sums = np.array([sum(r for r, s in zip(ranks, signs, strict=True) if s)
                     for signs in itertools.product((0, 1), repeat=d.size)])
    greater, less = float(np.mean(sums >= observed)), float(np.mean(sums <= observed))
    return {"greater": greater, "less": less, "two-sided": min(1.0, 2 * min(greater, less))}[alternative]


@pytest.mark.parametrize("alternative", ["two-sided", "greater", "less"])
def test_signed_rank_is_exact_against_enumeration(alternative: str) -> None:
    d = np.array([1.3, -0.4, 2.2, 0.7, -1.1, 3.5, 0.2, 1.9, -0.05, 2.8])
    result = signed_rank(d, alternative)
    assert result.exact
    assert result.pvalue == pytest.approx(brute_force_signed_rank(d, alternative), rel=1e-12)


def test_signed_rank_falls_back_with_ties_and_says_so() -> None:
    result = signed_rank(np.array([1.0, 1.0, -2.0, 3.0, 0.0, 4.0]))
    assert not result.exact and 0.0 < result.pvalue < 1.0
    assert math.isnan(signed_rank(np.zeros(4)).pvalue)


def _spec(test: str = "superiority", family: str = "f", cid: str = "c") -> ClaimSpec:
    return ClaimSpec(cid, family, "q?", test, "final_total_reward", "qmacn", "cmarl")


SEEDS = list(range(8))


def test_tost_t_matches_a_hand_computation() -> None:
    a = summarize([41.0, 42.5, 40.2, 43.1, 41.7, 40.9, 42.0, 41.4], SEEDS)
    b = summarize([40.83, 42.97, 40.06, 42.22, 42.11, 40.58, 41.14, 41.99], SEEDS)
    r = claim_result(_spec("equivalence"), a, b, margin_pct=5.0)
    d = np.array(a.values) - np.array(b.values)
    assert r.rank_exact   # no zeros, no tied magnitudes
    delta = 0.05 * np.mean(b.values)
    se = d.std(ddof=1) / math.sqrt(d.size)
    p_lower = stats.t.sf((d.mean() + delta) / se, d.size - 1)   # H0: mean <= -delta
    p_upper = stats.t.cdf((d.mean() - delta) / se, d.size - 1)  # H0: mean >= +delta
    assert r.delta == pytest.approx(delta)
    assert r.p_t == pytest.approx(max(p_lower, p_upper), rel=1e-10)
    assert r.p_rank == pytest.approx(max(brute_force_signed_rank(d + delta, "greater"),
                                         brute_force_signed_rank(d - delta, "less")), rel=1e-12)
    h = stats.t.ppf(0.95, d.size - 1) * se          # the TOST interval is the 90 % one
    assert r.diff_ci == pytest.approx((d.mean() - h, d.mean() + h))


def test_superiority_p_values_and_interval() -> None:
    a = summarize([5.0, 6.1, 5.5, 6.3, 5.9, 6.6, 5.2, 6.0], SEEDS)
    b = summarize([4.13, 5.02, 5.17, 5.21, 4.46, 5.08, 4.95, 5.34], SEEDS)
    r = claim_result(_spec(), a, b, margin_pct=10.0)
    d = np.array(a.values) - np.array(b.values)
    assert r.p_t == pytest.approx(stats.ttest_1samp(d, 0.0).pvalue)
    assert r.p_rank == pytest.approx(brute_force_signed_rank(d, "two-sided"))
    assert r.n_pairs == 8 and math.isnan(r.delta)
    assert r.rel_pct == pytest.approx(100 * d.mean() / np.mean(b.values))


def test_pairs_only_on_shared_seeds() -> None:
    a = summarize([1.0, 2.0, 3.0, 4.0], [0, 1, 2, 3])
    b = summarize([0.5, 1.5, 2.0], [1, 2, 9])
    r = claim_result(_spec(), a, b, margin_pct=10.0)
    assert r.n_pairs == 2 and r.diff == pytest.approx(((2.0 - 0.5) + (3.0 - 1.5)) / 2)


def test_verdicts_need_both_tests_and_holm_stays_within_a_family() -> None:
    rng = np.random.default_rng(3)
    base = rng.normal(40.0, 3.0, 20)
    seeds = list(range(20))
    up = summarize(base + 5.0 + rng.normal(0, 1, 20), seeds)
    down = summarize(base - 5.0 + rng.normal(0, 1, 20), seeds)
    same = summarize(base + rng.normal(0, 0.5, 20), seeds)
    ref = summarize(base, seeds)
    few_a = summarize([2.0, 3.0, 4.0, 5.0, 6.0], range(5))
    few_b = summarize([1.0, 1.9, 2.95, 4.1, 4.8], range(5))
    results = decide([
        claim_result(_spec(cid="up"), up, ref, 10.0),
        claim_result(_spec(cid="down"), down, ref, 10.0),
        claim_result(_spec("equivalence", cid="same"), same, ref, 10.0),
        claim_result(_spec("equivalence", cid="far"), up, ref, 10.0),
        claim_result(_spec(family="g", cid="few"), few_a, few_b, 10.0),
    ], alpha=0.05)
    by_id = {r.spec.id: r for r in results}
    assert by_id["up"].verdict == "holds" and by_id["down"].verdict == "reversed"
    assert by_id["same"].verdict == "equivalent" and by_id["far"].verdict == "not shown"
    # 5 pairs: the t-test is significant, the smallest exact two-sided Wilcoxon p is 1/16: undetermined
    few = by_id["few"]
    assert few.p_t < 0.05 and few.p_rank == pytest.approx(0.0625) and few.verdict == "undetermined"
    # family g has one claim: its Holm value is its own p; family f has four
    assert few.p_t_holm == pytest.approx(few.p_t)
    f_ps = sorted(r.p_t for r in results if r.spec.family == "f")
    assert min(r.p_t_holm for r in results if r.spec.family == "f") == pytest.approx(min(1.0, 4 * f_ps[0]))


def test_an_untestable_claim_still_counts_in_its_family() -> None:
    seeds = list(range(10))
    a = summarize([5.0 + 0.1 * i + 0.013 * i * i for i in seeds], seeds)
    b = summarize([4.0 + 0.12 * i for i in seeds], seeds)
    tested = claim_result(_spec(cid="t"), a, b, 10.0)
    missing = claim_result(_spec(cid="m"), a, summarize([]), 10.0)
    out = {r.spec.id: r for r in decide([tested, missing], alpha=0.05)}
    assert out["m"].n_pairs == 0 and math.isnan(out["m"].p_t_holm) and out["m"].verdict == "undetermined"
    assert out["t"].p_t_holm == pytest.approx(min(1.0, 2 * tested.p_t))      # a family of 2, not of 1
    assert out["t"].p_rank_holm == pytest.approx(min(1.0, 2 * tested.p_rank))


def test_the_committed_claims_file_loads_and_names_existing_benchmarks() -> None:
    cfg = load_claims(ROOT / "docs/results/main_20seeds/claims.yaml")
    assert cfg.families == ["main", "noise", "controls"]
    assert {c.test for c in cfg.claims} == {"superiority", "equivalence"}
    assert cfg.margin_pct == 10.0 and cfg.alpha == 0.05


@pytest.mark.parametrize(("claim", "key"), [
    ({"a": "qmacn_typo"}, "claims[0].a"),
    ({"b": "qmacn"}, "claims[0].b"),
    ({"test": "bigger"}, "claims[0].test"),
])
def test_bad_claims_name_the_field(claim: dict, key: str) -> None:
    good = {"id": "x", "family": "f", "question": "?", "test": "superiority", "metric": "final_total_reward",
            "a": "qmacn", "b": "cmarl"}
    with pytest.raises(ConfigError) as err:
        build(ClaimsConfig, {"claims": [{**good, **claim}]})
    assert err.value.key == key


def test_duplicate_ids_and_empty_files_are_refused() -> None:
    good = {"id": "x", "family": "f", "question": "?", "test": "superiority", "metric": "final_total_reward",
            "a": "qmacn", "b": "cmarl"}
    with pytest.raises(ConfigError, match="used twice"):
        build(ClaimsConfig, {"claims": [good, good]})
    with pytest.raises(ConfigError, match="at least one"):
        build(ClaimsConfig, {"claims": []})


def test_claims_on_run_folders_section_and_json(tmp_path: Path) -> None:
    specs = []
    for seed in range(8):
        specs.append(_run(tmp_path, "qmacn", seed, 0.5 + 0.02 * seed, 0.2))
        specs.append(_run(tmp_path, "cmarl", seed, 0.3 + 0.03 * seed, 0.2))
    cfg = build(ClaimsConfig, {"claims": [
        {"id": "r", "family": "main", "question": "reward?", "test": "superiority",
         "metric": "final_total_reward", "a": "qmacn", "b": "cmarl"},
        {"id": "s", "family": "main", "question": "support?", "test": "superiority",
         "metric": "greedy_support", "a": "qmacn", "b": "cmarl"},
        {"id": "n", "family": "noise", "question": "missing run?", "test": "superiority",
         "metric": "noisy_support", "a": "qmacn_dual", "b": "qmacn"},
    ]})
    decided = evaluate(cfg, Results(tmp_path, specs), 0.5)
    by_id = {r.spec.id: r for r in decided}
    assert by_id["r"].n_pairs == 8 and by_id["r"].verdict == "holds"
    assert by_id["s"].mean_a > by_id["s"].mean_b
    assert by_id["n"].n_pairs == 0 and by_id["n"].verdict == "undetermined"
    lines = section(cfg, decided)
    assert any(line.startswith("### Family `main` (2 claims") for line in lines)
    assert sum(line.startswith("| `") for line in lines) == 3
    data = json.loads(json.dumps(to_json(cfg, decided)))   # NaN written as null: valid JSON
    assert [c["verdict"] for c in data["claims"]] == ["holds", by_id["s"].verdict, "undetermined"]
    assert data["claims"][2]["p_t"] is None


def test_decision_t_decides_by_the_t_test_and_says_so() -> None:
    few_a = summarize([2.0, 3.0, 4.0, 5.0, 6.0], range(5))
    few_b = summarize([1.0, 1.9, 2.95, 4.1, 4.8], range(5))
    result = claim_result(_spec(), few_a, few_b, 10.0)
    both = decide([result], alpha=0.05)[0]
    t_only = decide([result], alpha=0.05, decision="t")[0]
    assert both.verdict == "undetermined"          # the rank test cannot go below 0.0625 with 5 pairs
    assert t_only.p_t_holm < 0.05 and t_only.p_rank_holm == pytest.approx(0.0625)
    assert t_only.verdict == "holds"
    claims = {"claims": [{"id": "x", "family": "f", "question": "?", "test": "superiority",
                          "metric": "final_total_reward", "a": "qmacn", "b": "cmarl"}]}
    cfg = build(ClaimsConfig, {**claims, "decision": "t"})
    assert "rest on the t-tests alone" in section(cfg, [t_only])[2]
    assert to_json(cfg, [t_only])["decision"] == "t"
    default = build(ClaimsConfig, claims)
    assert default.decision == "t_and_rank" and "decision" not in to_json(default, [both])
    with pytest.raises(ConfigError) as err:
        build(ClaimsConfig, {**claims, "decision": "rank"})
    assert err.value.key == "decision"
