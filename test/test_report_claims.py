"""The claims table of experiments/report.py: Holm over the table, one verdict per claim, NaN undetermined."""

from __future__ import annotations

import math

from qmacn_ros.experiments.aggregate import Summary, summarize
from qmacn_ros.experiments.report import CLAIM_HEADER, claims_table, verdict

SEEDS = [0, 1, 2, 3, 4]


def _verdict_cell(row: str) -> str:
    return row.split("|")[2].strip()


def test_claims_table_rows_and_verdicts():
    hi = summarize([10.0, 11.0, 10.5, 10.2, 9.8], SEEDS)
    lo = summarize([9.0, 9.8, 9.7, 9.1, 8.9], SEEDS)
    noise = summarize([1.0, 2.0, 3.0, 2.5, 1.5], SEEDS)
    rows = claims_table([
        ("hi > lo", hi, lo),
        ("lo > hi", lo, hi),
        ("noise > noise'", noise, summarize([1.2, 1.5, 2.9, 2.6, 1.0], SEEDS)),
        ("one seed", Summary(1.0, math.nan, 1, (1.0,), (0,)), Summary(0.0, math.nan, 1, (0.0,), (0,))),
        ("missing", summarize([]), lo),
    ])
    assert rows[:2] == CLAIM_HEADER
    body = rows[2:]
    assert [_verdict_cell(r) for r in body] == ["**holds**", "**does not hold**", "**undetermined**",
                                                "**undetermined**", "undetermined (not measured)"]
    assert all(r.count("|") == CLAIM_HEADER[0].count("|") for r in body)
    assert "paired t / Wilcoxon, 5 pairs" in body[0]
    assert "+" in body[0].split("|")[5]          # relative effect with its sign


def test_single_claim_verdict_never_turns_nan_into_holds():
    """The old bug: a NaN Welch p-value (zero variance) became p = 0 and 'holds'."""
    text = verdict(summarize([1.0, 1.0, 1.0]), summarize([0.0, 0.0, 0.0]))
    assert text.startswith("undetermined")
    assert verdict(summarize([1.0, math.nan, 2.0]), summarize([0.0, 0.5, 0.2])).startswith("undetermined")
