"""Comparisons of runs (experiments.aggregate): paired tests, effect sizes, Holm, NaN (#14 item 7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from qmacn_ros.experiments.aggregate import Summary, compare, decide, holm, holm_verdicts, summarize

SEEDS = [3, 1, 4, 5, 9]
A = [10.0, 11.0, 10.5, 10.2, 9.8]
D = [1.0, 1.2, 0.8, 1.1, 0.9]                      # a - b per seed
B = [a - d for a, d in zip(A, D, strict=True)]


def test_paired_comparison_by_hand():
    """Differences 1, 1.2, 0.8, 1.1, 0.9: mean 1, sum of squares 0.1, sd sqrt(0.025), se sd/sqrt(5)."""
    c = compare(summarize(A, SEEDS), summarize(B, SEEDS))
    assert c.paired and c.n_pairs == 5
    sd = math.sqrt(0.1 / 4)
    se = sd / math.sqrt(5)
    assert c.diff == pytest.approx(1.0)
    t975 = 2.7764451051977987                           # t quantile, 4 degrees of freedom
    assert c.diff_ci == pytest.approx((1.0 - t975 * se, 1.0 + t975 * se), rel=1e-9)
    assert c.p_t == pytest.approx(2 * stats.t.sf(1.0 / se, 4), rel=1e-9)
    assert c.p_rank == pytest.approx(2 / 32)            # exact Wilcoxon: all 5 signs positive
    assert c.std_effect == pytest.approx(1.0 / sd)      # d_z = 6.32
    lo, hi = c.std_ci
    assert lo < 1.0 / sd < hi and lo > 1.0
    # the CI of d_z inverts the noncentral t: at its ends the observed t sits at the 97.5 / 2.5 % points
    t_obs = 1.0 / se
    assert stats.nct.cdf(t_obs, 4, lo * math.sqrt(5)) == pytest.approx(0.975, abs=1e-6)
    assert stats.nct.cdf(t_obs, 4, hi * math.sqrt(5)) == pytest.approx(0.025, abs=1e-6)
    mean_b = float(np.mean(B))
    assert c.rel_pct == pytest.approx(100.0 / mean_b)
    assert c.rel_ci == pytest.approx(tuple(100.0 * x / mean_b for x in c.diff_ci))


def test_pairing_follows_the_seeds_not_the_order():
    order = [4, 0, 3, 1, 2]
    shuffled = summarize([B[i] for i in order], [SEEDS[i] for i in order])
    c = compare(summarize(A, SEEDS), shuffled)
    assert c.paired and c.diff == pytest.approx(1.0) and c.p_t < 1e-3
    # only the common seeds are paired: seed 7 of b has no partner
    partial = summarize([*B[:3], 0.0], [*SEEDS[:3], 7])
    c = compare(summarize(A, SEEDS), partial)
    assert c.n_pairs == 3 and c.diff == pytest.approx(np.mean(D[:3]))


def test_pairing_removes_the_between_seed_spread():
    """Seeds differ a lot (5 ... 45) but a beats b by 1 +- 0.1 on every seed: paired sees it, Welch not."""
    base = [5.0, 15.0, 25.0, 35.0, 45.0]
    a = [x + d for x, d in zip(base, D, strict=True)]
    paired = compare(summarize(a, SEEDS), summarize(base, SEEDS))
    unpaired = compare(summarize(a), summarize(base))
    assert not unpaired.paired
    assert unpaired.p_t == pytest.approx(stats.ttest_ind(a, base, equal_var=False).pvalue)
    assert paired.p_t < 1e-3 < 0.5 < unpaired.p_t
    assert unpaired.p_rank == pytest.approx(stats.mannwhitneyu(a, base, alternative="two-sided").pvalue)
    assert math.isnan(unpaired.std_ci[0])


def test_holm_by_hand():
    """m = 4 finite: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 -> max(0.06, 0.04)."""
    out = holm([0.01, 0.04, 0.03, math.nan, 0.005])
    assert out[:3] == pytest.approx([0.03, 0.06, 0.06])
    assert math.isnan(out[3]) and out[4] == pytest.approx(0.02)
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    assert holm([]) == []


def test_nan_is_undetermined_never_holds():
    one = compare(Summary(1.0, math.nan, 1, (1.0,), (1,)), Summary(0.0, math.nan, 1, (0.0,), (1,)))
    assert math.isnan(one.p_t) and decide(one, one.p_t) == "undetermined"
    constant = compare(summarize([1.0, 1.0, 1.0]), summarize([0.0, 0.0, 0.0]))   # zero variance
    assert math.isnan(constant.p_t)
    same = compare(summarize([1.0, 2.0, 3.0], [1, 2, 3]), summarize([1.0, 2.0, 3.0], [1, 2, 3]))
    assert math.isnan(same.p_t) and math.isnan(same.p_rank)
    missing = compare(summarize([]), summarize([1.0, 2.0]))
    nan_values = compare(summarize([1.0, math.nan, 3.0]), summarize([0.0, 0.1, 0.2]))
    verdicts = holm_verdicts([one, constant, same, missing, nan_values])
    assert [v.verdict for v in verdicts] == ["undetermined"] * 5


def test_one_verdict_per_claim_after_holm():
    strong = compare(summarize(A, SEEDS), summarize(B, SEEDS))                  # p = 1.5e-4
    reversed_ = compare(summarize(B, SEEDS), summarize(A, SEEDS))
    weak = compare(summarize([1.0, 2.0, 3.0, 2.5, 1.5], SEEDS), summarize([1.2, 1.5, 2.9, 2.6, 1.0], SEEDS))
    out = holm_verdicts([strong, reversed_, weak])
    assert [c.verdict for c in out] == ["holds", "does not hold", "undetermined"]
    assert out[0].p_holm == pytest.approx(min(1.0, 3 * min(strong.p_t, reversed_.p_t)), rel=1e-9)
    # a claim significant alone (p = 0.03) that does not survive the correction for 3 claims
    marginal = compare(summarize([1.0, 2.0, 3.0, 4.0, 5.0], SEEDS),
                       summarize([0.5, 1.9, 2.2, 3.9, 4.3], SEEDS))
    assert 0.01 < marginal.p_t < 0.05
    assert holm_verdicts([marginal])[0].verdict == "holds"
    assert holm_verdicts([marginal, weak, weak])[0].verdict == "undetermined"


def test_summarize_keys_must_match_the_values():
    with pytest.raises(ValueError, match="keys"):
        summarize([1.0, 2.0], [1])
    assert summarize([1.0, 2.0], [7, 8]).keys == (7, 8) and summarize([1.0]).keys == ()


def test_standardised_effect_interval_is_symmetric_in_the_sign():
    up = compare(summarize(A, SEEDS), summarize(B, SEEDS))
    down = compare(summarize(B, SEEDS), summarize(A, SEEDS))
    assert down.std_effect == pytest.approx(-up.std_effect)
    assert down.std_ci == pytest.approx((-up.std_ci[1], -up.std_ci[0]))


def test_huge_standardised_effects_use_the_large_sample_interval():
    """d_z = 100 on 3 pairs (t = 173): dz +- 1.96 sqrt(1/3 + 100^2 / 4)."""
    a = summarize([1.1, 1.2, 1.3], [0, 1, 2])
    b = summarize([1.0 - 0.001, 1.1 + 0.001, 1.2], [0, 1, 2])   # differences 0.101, 0.099, 0.1
    c = compare(a, b)
    dz = c.std_effect
    assert dz == pytest.approx(0.1 / 0.001, rel=1e-6)
    half = 1.959963984540054 * math.sqrt(1 / 3 + dz**2 / 4)
    assert c.std_ci == pytest.approx((dz - half, dz + half), rel=1e-9)


@pytest.mark.parametrize("dz", [2.099, 2.1009, 2.12])
def test_the_dz_interval_survives_nan_in_the_noncentral_t_tail(dz):
    """scipy's noncentral t cdf is NaN at some points far in its left tail (near nc = -9.3 for
    t = 4.69, df 4), where a wide bracket sent the root finder: no interval came out for these d_z.
    The interval still inverts the cdf at both ends."""
    from qmacn_ros.experiments.aggregate import _dz_interval

    lo, hi = _dz_interval(dz, 5)
    t_obs = dz * math.sqrt(5)
    assert stats.nct.cdf(t_obs, 4, lo * math.sqrt(5)) == pytest.approx(0.975, abs=1e-6)
    assert stats.nct.cdf(t_obs, 4, hi * math.sqrt(5)) == pytest.approx(0.025, abs=1e-6)
