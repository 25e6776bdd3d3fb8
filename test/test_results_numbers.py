"""Every number docs/results.md quotes is a value of its section's committed reports, at the precision quoted,
or on the commented allow-list of docs/results/sections.yaml (experiments/page_numbers.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from qmacn_ros.experiments import page_numbers as pn
from qmacn_ros.experiments.page_numbers import Section, SectionsConfig, matches, parse, quotes, unmatched
from qmacn_ros.schema import ConfigError, build

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
PAGE = ROOT / "docs" / "results.md"


def test_every_number_of_the_page_is_a_value_of_its_reports() -> None:
    config = pn.load_sections(RESULTS / pn.SECTIONS_FILE)
    assert unmatched(PAGE.read_text(encoding="utf-8"), RESULTS, config) == []


def test_every_section_of_the_page_names_its_reports() -> None:
    config = pn.load_sections(RESULTS / pn.SECTIONS_FILE)
    headings = [h for h, _, _ in pn.page_sections(PAGE.read_text(encoding="utf-8"))]
    assert len(headings) >= 15
    named = [s.heading for s in config.sections]
    for heading in headings:
        assert [n for n in named if heading.startswith(n)], heading


def _experiment_8() -> tuple[Section, str]:
    config = pn.load_sections(RESULTS / pn.SECTIONS_FILE)
    for heading, _start, text in pn.page_sections(PAGE.read_text(encoding="utf-8")):
        if heading.startswith("Experiment 8 "):
            return next(s for s in config.sections if heading.startswith(s.heading)), text
    raise AssertionError("no Experiment 8 section")


def test_a_wrong_number_in_a_copy_of_a_section_is_caught() -> None:
    section, text = _experiment_8()
    config = SectionsConfig(sections=(section,))
    assert "+43.5 % [31.6, 55.3]" in text
    assert unmatched(text, RESULTS, config) == []
    # one number off by one in its last digit (the report's 43.48 is quoted 43.5)
    wrong = text.replace("+43.5 % [31.6, 55.3]", "+43.6 % [31.6, 55.3]", 1)
    problems = unmatched(wrong, RESULTS, config)
    assert any("43.6" in p for p in problems), problems
    # the report's own value, correctly rounded, in a claim it does not belong to (the CI of another)
    swapped = text.replace("+43.5 % [31.6, 55.3]", "+43.5 % [10.3, 32.5]", 1)
    assert [p for p in unmatched(swapped, RESULTS, config) if "[10.3, 32.5]" in p]


def test_a_stale_holm_value_beside_its_p_is_caught() -> None:
    section, text = _experiment_8()
    config = SectionsConfig(sections=(section,))
    stale = text.replace("Holm 0.006 over the 11", "Holm 0.003 over the 11", 1)
    assert stale != text
    assert [p for p in unmatched(stale, RESULTS, config) if "p 0.0005, Holm 0.003" in p]


def test_a_p_and_holm_cell_of_a_table_must_be_one_claim(tmp_path: Path) -> None:
    (tmp_path / "exp").mkdir()
    rows = [{"claim": "a > b", "p_t": 0.2348, "p_holm": 0.4696, "p_rank": 0.0625, "p_rank_holm": 0.5}]
    (tmp_path / "exp" / "report.json").write_text(json.dumps({"claims_tables": {"controls": rows}}))
    config = SectionsConfig(sections=(Section(heading="E", sources=("exp",)),))
    table = "## E\n\n| claim | t: p / Holm | exact Wilcoxon: p / Holm |\n|---|---|---|\n| a > b | {} | {} |\n"
    assert unmatched(table.format("0.23 / 0.47", "0.0625 / 0.5"), tmp_path, config) == []
    # 0.2348 written 0.24 (a double rounding through 0.235): each number alone is no report value ...
    assert unmatched(table.format("0.24 / 0.47", "0.0625 / 0.5"), tmp_path, config)
    # ... and the t-test's pair under the Wilcoxon header is caught though both numbers are report values
    wrong = unmatched(table.format("0.23 / 0.47", "0.23 / 0.47"), tmp_path, config)
    assert wrong == ["section 'E': '0.23 / 0.47' is no one claim of ['exp']"]


def test_quotes_skip_dates_times_links_code_headings_and_experiment_numbers() -> None:
    text = ("# Experiment 12 with 5 seeds\n"
            "On 2026-12-15 at 05:39 Experiment 7 gave +27.8 % [8.8, 46.8] over 10 000 episodes "
            "([report](results/all_10k/results.md), `--seeds 200-204`, u16, cmarl_w64), p = 1.3e-05, −13 %.")
    assert [q.text for q in quotes(text)] == ["27.8", "8.8", "46.8", "10 000", "1.3e-05", "13"]
    assert parse("10 000").value == 10000 and parse("−4.8").value == -4.8


@pytest.mark.parametrize(("quoted", "value", "expected"), [
    ("27.8", 27.785, True),       # rounds to the quoted one decimal
    ("27.8", 27.74, False),
    ("9.4", 9.346, False),        # a double rounding (9.346 -> 9.35 -> 9.4) is a different value
    ("0.46", 0.4598, True),
    ("46", 0.4598, False),        # an integer is exact unless it is a percentage
    ("1.3e-05", 1.335e-05, True),
    ("1.3e-05", 1.36e-05, False),
    ("5", 5, True),
    ("5", 5.2, False),
])
def test_a_quoted_number_matches_a_value_at_its_precision(quoted: str, value: float, expected: bool) -> None:
    assert matches(parse(quoted), value) is expected


def test_an_integer_percentage_rounds_and_a_fraction_may_be_quoted_in_percent() -> None:
    q = quotes("QMACN reaches 89 % of the ceiling")[0]
    assert q.percent and matches(q, 0.893) and matches(q, 89.4) and not matches(q, 0.884)


def test_report_values_include_json_list_means(tmp_path: Path) -> None:
    (tmp_path / "exp").mkdir()
    (tmp_path / "exp" / "greedy.json").write_text(json.dumps({"trained": [40.8, 28.6, 38.9]}))
    config = SectionsConfig(sections=(Section(heading="E", sources=("exp",)),))
    assert unmatched("## E\ntrained mean 36.1 (40.8, 28.6, 38.9)\n", tmp_path, config) == []
    problems = unmatched("## E\ntrained mean 36.2\n", tmp_path, config)
    assert problems and "36.2" in problems[0]
    assert unmatched("## F\n1\n", tmp_path, config)[0].endswith(f"is not in {pn.SECTIONS_FILE}")


def test_sections_config_is_validated(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="sources"):
        build(SectionsConfig, {"sections": [{"heading": "E", "sources": []}]}, "")
    (tmp_path / "sections.yaml").write_text("sections:\n  - heading: E\n    sources: [nowhere]\n")
    config = pn.load_sections(tmp_path / "sections.yaml")
    with pytest.raises(ConfigError, match="nowhere"):
        unmatched("## E\n1.5\n", tmp_path, config)
