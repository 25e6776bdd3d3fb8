"""The findings table of docs/results.md (experiments/findings.py): read from the reports' JSON, one answer
per question, and the committed page equal to what the committed reports give."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from qmacn_ros.experiments.findings import (
    BEGIN,
    END,
    FINDINGS_FILE,
    Finding,
    FindingsConfig,
    answer,
    load_findings,
    page_table,
    render,
    update_page,
)
from qmacn_ros.schema import ConfigError, build

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"


def _reports(tmp: Path) -> Path:
    (tmp / "exp").mkdir()
    row = {"claim": "QMACN (ideal) reaches a higher final total reward than CMARL", "verdict": "holds",
           "rel_pct": 21.4, "rel_ci": [8.0, 34.8], "p_t": 0.006, "p_holm": 0.029, "n_pairs": 5}
    other = {**row, "claim": "CMARL beats the random walk", "verdict": "undetermined", "p_t": 0.4,
             "p_holm": 0.8}
    untestable = {**row, "claim": "not testable", "p_t": None, "p_holm": None}
    tables = {"claims_tables": {"paper": [row, other, untestable]}}
    (tmp / "exp" / "report.json").write_text(json.dumps(tables))
    (tmp / "pre").mkdir()
    claims = [{"id": "eq", "family": "controls", "verdict": "equivalent", "rel_pct": 1.3,
               "rel_ci": [-4.0, 6.6], "p_t_holm": 0.01, "p_rank_holm": 0.02, "n_pairs": 20},
              {"id": "other", "family": "controls", "verdict": "holds", "rel_pct": 30.0, "rel_ci": [20, 40],
               "p_t_holm": 0.001, "p_rank_holm": 0.001, "n_pairs": 20}]
    (tmp / "pre" / "claims.json").write_text(json.dumps({"claims": claims}))
    return tmp


def test_answers_come_from_the_named_claim(tmp_path: Path) -> None:
    results = _reports(tmp_path)
    a = answer(results, Finding("QMACN > CMARL?", "Exp 8", "exp", "paper", "QMACN (ideal) reaches"))
    assert a.verdict == "holds" and a.p_corrected == 0.029 and a.n_pairs == 5
    assert a.correction == "Holm over 2 (t)"        # the untestable claim is not in the table's family
    b = answer(results, Finding("as good?", "Exp 12", "pre", "prestated", "eq"))
    assert b.p_corrected == 0.02 and b.correction.startswith("Holm over 2")
    rows = render(results, FindingsConfig((Finding("as good?", "Exp 12", "pre", "prestated", "eq"),)))
    assert rows[2] == ("| as good? | yes, within the margin | Exp 12 (20 seeds) | +1.3 % [-4.0, +6.6] | "
                       "0.02 (Holm over 2 (t and Wilcoxon: the larger)) | **equivalent** |")


def test_a_claims_file_decided_by_the_t_test_quotes_its_t_p(tmp_path: Path) -> None:
    results = _reports(tmp_path)
    data = json.loads((results / "pre" / "claims.json").read_text())
    (results / "pre" / "claims.json").write_text(json.dumps({"decision": "t", **data}))
    b = answer(results, Finding("as good?", "Exp 11", "pre", "prestated", "eq"))
    assert b.p_corrected == 0.01 and b.correction == "Holm over 2 (t)"


def test_a_finding_that_names_no_single_claim_is_an_error(tmp_path: Path) -> None:
    results = _reports(tmp_path)
    with pytest.raises(ConfigError, match="0 claims"):
        answer(results, Finding("q", "e", "exp", "paper", "nothing like it"))
    with pytest.raises(ConfigError, match="does not exist"):
        answer(results, Finding("q", "e", "nowhere", "controls", "x"))


def test_one_answer_per_question() -> None:
    f = {"question": "q", "experiment": "e", "source": "s", "table": "paper", "claim": "c"}
    with pytest.raises(ConfigError, match="asked twice"):
        build(FindingsConfig, {"findings": [f, f]})
    with pytest.raises(ConfigError, match=r"findings\[0\]\.table"):
        build(FindingsConfig, {"findings": [{**f, "table": "hand"}]})


def test_update_page_replaces_only_the_block(tmp_path: Path) -> None:
    page = tmp_path / "results.md"
    page.write_text(f"# Results\n\n{BEGIN}\nold\n{END}\n\nprose stays\n")
    assert update_page(page, ["| a |", "|---|"])
    assert page.read_text() == f"# Results\n\n{BEGIN}\n| a |\n|---|\n{END}\n\nprose stays\n"
    assert not update_page(page, ["| a |", "|---|"])
    assert page_table(page) == ["| a |", "|---|"]
    page.write_text("no markers")
    with pytest.raises(ConfigError, match="needs exactly one"):
        update_page(page, [])


def test_the_committed_page_quotes_the_committed_reports() -> None:
    """docs/results.md's findings table is what `qmacn-results findings` makes of the committed reports."""
    config = load_findings(RESULTS / FINDINGS_FILE)
    assert page_table(ROOT / "docs" / "results.md") == render(RESULTS, config)
