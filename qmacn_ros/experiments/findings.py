"""The findings table that opens docs/results.md: one answer per question, generated from the committed
reports (issue 24 item 5), never typed by hand.

``docs/results/findings.yaml`` lists the questions; each names the report that answers it and the claim
there: a pre-stated claim of ``claims.json`` (by id), a row of a report's claims tables in ``report.json``
(``paper`` or ``controls``, by the claim's text), or a row of an update-schedule study's ``schedule.json``
(``schedule``). :func:`render` turns them into markdown rows (effect with its CI, the corrected p, the
verdict, the answer in a word) and :func:`update_page` writes them between the page's markers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from qmacn_ros.schema import ConfigError, build, load_yaml

FINDINGS_FILE = "findings.yaml"
BEGIN, END = "<!-- findings:begin (qmacn-results findings) -->", "<!-- findings:end -->"
Table = Literal["prestated", "paper", "controls", "schedule"]
#: where each kind of table lives in a report folder
SOURCE_FILE = {"prestated": "claims.json", "paper": "report.json", "controls": "report.json",
               "schedule": "schedule.json"}
ANSWERS = {"holds": "yes", "does not hold": "no: the reverse", "reversed": "no: the reverse",
           "undetermined": "not shown", "equivalent": "yes, within the margin", "not shown": "not shown"}


@dataclass(frozen=True)
class Finding:
    """One question and the claim of one report that answers it."""

    question: str
    experiment: str
    source: str    # a folder under docs/results
    table: Table
    claim: str     # the claim's id (prestated) or the start of its text (the other tables)


@dataclass(frozen=True)
class FindingsConfig:
    findings: tuple[Finding, ...]

    def __post_init__(self) -> None:
        if not self.findings:
            raise ConfigError("findings", "must list at least one question")
        questions = [f.question for f in self.findings]
        twice = sorted({q for q in questions if questions.count(q) > 1})
        if twice:
            raise ConfigError("findings", f"question {twice[0]!r} is asked twice: one answer per question")


def load_findings(path: str | Path) -> FindingsConfig:
    """Load and validate findings.yaml."""
    return build(FindingsConfig, load_yaml(path), "")


@dataclass(frozen=True)
class Answer:
    """What a report says about one finding (numbers as stored, NaN where the report has none)."""

    finding: Finding
    verdict: str
    rel_pct: float
    rel_ci: tuple[float, float]
    p_corrected: float
    correction: str
    n_pairs: int


def _num(x: Any) -> float:
    return math.nan if x is None else float(x)


def _claim_rows(results: Path, finding: Finding) -> list[dict[str, Any]]:
    path = results / finding.source / SOURCE_FILE[finding.table]
    if not path.is_file():
        raise ConfigError(f"{finding.question!r}", f"{path} does not exist (rebuild the report first)")
    data = json.loads(path.read_text())
    if finding.table == "prestated":
        return data["claims"]
    if finding.table == "schedule":
        return data.get("claims", [])
    return data["claims_tables"].get(finding.table, [])


def answer(results: Path, finding: Finding) -> Answer:
    """The claim ``finding`` names, read from its report under ``results``; ConfigError if it is not there."""
    rows = _claim_rows(results, finding)
    if finding.table == "prestated":
        hits = [r for r in rows if r["id"] == finding.claim]
    else:
        hits = [r for r in rows if r["claim"].startswith(finding.claim)]
    if len(hits) != 1:
        raise ConfigError(f"{finding.question!r}", f"{len(hits)} claims of {finding.source} "
                                                   f"({finding.table}) match {finding.claim!r}; expected one")
    row = hits[0]
    if finding.table == "prestated":
        family = sum(1 for r in rows if r["family"] == row["family"])
        decision = json.loads((results / finding.source / SOURCE_FILE["prestated"]).read_text()).get(
            "decision", "t_and_rank")
        p, how = ((_num(row["p_t_holm"]), "t") if decision == "t" else
                  (max(_num(row["p_t_holm"]), _num(row["p_rank_holm"])), "t and Wilcoxon: the larger"))
        return Answer(finding, row["verdict"], _num(row["rel_pct"]), tuple(_num(x) for x in row["rel_ci"]),
                      p, f"Holm over {family} ({how})", int(row["n_pairs"]))
    family = sum(1 for r in rows if r.get("p_t") is not None)
    return Answer(finding, row["verdict"], _num(row["rel_pct"]), tuple(_num(x) for x in row["rel_ci"]),
                  _num(row["p_holm"]), f"Holm over {family} (t)", int(row["n_pairs"]))


HEADER = ["| question | answer | experiment | effect [95 % CI] | corrected p | verdict |",
          "|---|---|---|---|---|---|"]


def _effect(a: Answer) -> str:
    if not math.isfinite(a.rel_pct):
        return "n/a"
    lo, hi = a.rel_ci
    ci = f" [{lo:+.1f}, {hi:+.1f}]" if math.isfinite(lo) and math.isfinite(hi) else ""
    return f"{a.rel_pct:+.1f} %{ci}"


def row(a: Answer) -> str:
    """One markdown row of the findings table."""
    p = "n/a" if not math.isfinite(a.p_corrected) else f"{a.p_corrected:.2g}"
    return (f"| {a.finding.question} | {ANSWERS.get(a.verdict, a.verdict)} | {a.finding.experiment} "
            f"({a.n_pairs} seeds) | {_effect(a)} | {p} ({a.correction}) | **{a.verdict}** |")


def render(results: Path, config: FindingsConfig) -> list[str]:
    """The findings table (markdown lines) for every question of ``config``."""
    return [*HEADER, *(row(answer(results, f)) for f in config.findings)]


def update_page(page: Path, table: list[str]) -> bool:
    """Replace the block between the markers of ``page`` with ``table``; whether the page changed."""
    text = page.read_text()
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ConfigError(str(page), f"needs exactly one {BEGIN!r} ... {END!r} block")
    head, rest = text.split(BEGIN)
    _, tail = rest.split(END)
    new = head + BEGIN + "\n" + "\n".join(table) + "\n" + END + tail
    if new != text:
        page.write_text(new)
    return new != text


def page_table(page: Path) -> list[str]:
    """The table lines currently between the markers of ``page``."""
    text = page.read_text()
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n").splitlines()


__all__ = ["BEGIN", "END", "FINDINGS_FILE", "Answer", "Finding", "FindingsConfig", "answer", "load_findings",
           "page_table", "render", "row", "update_page"]
