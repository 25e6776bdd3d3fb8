"""Every number docs/results.md quotes is a value of its section's reports (test/test_results_numbers.py).

docs/results/sections.yaml names, for each section of the page (a `## ` heading, matched by its start), the
report files or folders under docs/results/ it quotes and an allow-list of the numbers that are not report
values (the paper's own numbers, dates, counts of runs), each with a comment there. A quoted number x with
d decimals matches a report value v (a number in its text, or the mean of a JSON list of numbers) when v,
or 100 v for a fraction (quoted in %), rounds to x at d decimals (scientific notation: at its significant
digits); an integer matches only an equal report value, except before "%" where it rounds. Signs are
ignored (the page writes "−13 %" for a report's -13.0). Headings, code spans, link targets, dates, clock
times and experiment numbers are not quoted numbers. An effect "+a % [l, u]", a pair "p x ... Holm y" and
a table cell "x / y" under a "p / Holm" header must moreover be one claim row of the JSON reports.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from qmacn_ros.schema import ConfigError, build, load_yaml

SECTIONS_FILE = "sections.yaml"
REPORT_SUFFIXES = (".json", ".md", ".yaml")

_NUMBER = re.compile(
    r"(?<![\w./])(?:\d{1,3}(?:[ \u202f\u2009]\d{3})+(?![\d.])|\d+(?:\.\d+)?(?:e[-+]?\d+)?)(?![\w.]*[A-Za-z_])"
)
_CODE = re.compile(r"`[^`]*`")
_LINK = re.compile(r"\]\([^)]*\)")
_DATE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b|\b\d{1,2}:\d{2}\b")
_EXPERIMENT = re.compile(r"\bExperiments? \d+(?:(?:-| and |, )\d+)*")


@dataclass(frozen=True)
class Quote:
    """One number as the page writes it: its text, value, decimals (significant digits for 1e-05), line."""

    text: str
    value: float
    decimals: int
    scientific: bool
    percent: bool
    line: int


@dataclass(frozen=True)
class Section:
    """One section of the page: its heading's start, its reports, the numbers allowed without a report."""

    heading: str
    sources: tuple[str, ...]
    allow: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.sources:
            raise ConfigError("sources", f"section {self.heading!r}: name at least one report")


@dataclass(frozen=True)
class SectionsConfig:
    """docs/results/sections.yaml."""

    sections: tuple[Section, ...] = field(default_factory=tuple)


def load_sections(path: str | Path) -> SectionsConfig:
    """Read and validate sections.yaml (a clear error naming the field)."""
    return build(SectionsConfig, load_yaml(path), "")


def parse(text: str, line: int = 0, rest: str = "") -> Quote:
    """One number as written ("10 000", "−4.8", "1.3e-05"); rest is the text after it (for "%")."""
    plain = re.sub(r"[ \u202f\u2009+]", "", text).replace("−", "-")
    mantissa = plain.split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return Quote(text, float(plain), decimals, "e" in plain, rest.lstrip().startswith("%"), line)


def quotes(text: str, first_line: int = 1) -> list[Quote]:
    """The numbers a piece of the page quotes (see the module docstring for what is left out)."""
    found: list[Quote] = []
    for offset, line in enumerate(text.split("\n")):
        if line.startswith("#"):
            continue
        line = _EXPERIMENT.sub(" ", _DATE.sub(" ", _LINK.sub("]", _CODE.sub(" ", line))))
        found += [parse(m.group(0), first_line + offset, line[m.end():]) for m in _NUMBER.finditer(line)]
    return found


def report_values(results: Path, sources: tuple[str, ...]) -> list[float]:
    """Every number in the named report files, or in the report files of the named folders (recursive)."""
    values: list[float] = []
    for source in sources:
        path = results / source
        if not path.exists():
            raise ConfigError("sources", f"{source!r} is not under {results}")
        files = [path] if path.is_file() else sorted(
            p for p in path.rglob("*") if p.is_file() and p.suffix in REPORT_SUFFIXES)
        for f in files:
            text = f.read_text(encoding="utf-8")
            values += [abs(float(m.group(0))) for m in re.finditer(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]
            if f.suffix == ".json":
                values += _list_means(json.loads(text))
    return values


def _list_means(node: object) -> list[float]:
    """The mean of every list of numbers in a JSON document (a per-seed list's mean over seeds)."""
    if isinstance(node, dict):
        return [m for v in node.values() for m in _list_means(v)]
    if not isinstance(node, list):
        return []
    numbers = [x for x in node if isinstance(x, (int, float)) and not isinstance(x, bool)]
    own = [abs(sum(numbers) / len(numbers))] if len(numbers) >= 2 and len(numbers) == len(node) else []
    return own + [m for v in node for m in _list_means(v)]


def matches(quote: Quote, value: float) -> bool:
    """Whether a report value, or 100 times it, is the quoted number at the quoted precision."""
    x = abs(quote.value)
    for v in (value, 100.0 * value) if value <= 1.0 else (value,):
        if quote.decimals == 0 and not quote.scientific and not quote.percent:
            if v == x:
                return True
            continue
        if quote.scientific:
            if x == 0:
                continue
            step = 10.0 ** (math.floor(math.log10(x)) - quote.decimals)
        else:
            step = 10.0 ** -quote.decimals
        if abs(v - x) <= step / 2 * (1 + 1e-9):
            return True
    return False


_SIGNED = r"[-+−]?\d+(?:\.\d+)?(?:e-\d+)?"
_EFFECT = re.compile(rf"({_SIGNED}) %\s+\[({_SIGNED}),\s+({_SIGNED})\]")
_P_HOLM = re.compile(r"\bp\s+(?:=\s+)?(\d\.\d+(?:e-\d+)?)[^.;)|]*?\bHolm\s+(?:p\s+)?(\d\.\d+(?:e-\d+)?)")


def report_rows(results: Path, sources: tuple[str, ...]) -> list[dict[str, object]]:
    """Every claim row of the named JSON reports (a mapping with rel_pct or p_t)."""
    rows: list[dict[str, object]] = []

    def walk(node: object) -> None:
        if isinstance(node, dict):
            if "rel_pct" in node or "p_t" in node:
                rows.append(node)
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    for source in sources:
        path = results / source
        files = [path] if path.is_file() else sorted(path.rglob("*.json"))
        for f in files:
            if f.suffix == ".json":
                walk(json.loads(f.read_text(encoding="utf-8")))
    return rows


def _signed(text: str, value: object) -> bool:
    """Whether a signed quoted number (−, + or none) is this report value at its precision."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    quote = parse(text)
    return matches(quote, abs(value)) and (quote.value < 0) == (value < 0 and quote.value != 0)


def _row_effect(row: dict[str, object], pct: str, low: str, high: str) -> bool:
    ci = row.get("rel_ci")
    return (isinstance(ci, list) and len(ci) == 2 and _signed(pct, row.get("rel_pct"))
            and _signed(low, ci[0]) and _signed(high, ci[1]))


def _row_p_holm(row: dict[str, object], p: str, holm: str) -> bool:
    return _signed(p, row.get("p_t")) and any(_signed(holm, row.get(k)) for k in ("p_holm", "p_t_holm"))


def _row_rank_holm(row: dict[str, object], p: str, holm: str) -> bool:
    return _signed(p, row.get("p_rank")) and _signed(holm, row.get("p_rank_holm"))


def _table_pairs(text: str) -> list[tuple[str, bool]]:
    """The "x / y" cells of table columns headed "... p / Holm" (a Wilcoxon column: the rank test's),
    each with whether it is a rank-test pair."""
    cells: list[tuple[str, bool]] = []
    header: list[str] = []
    for line in text.split("\n"):
        row = [c.strip() for c in line.strip().strip("|").split("|")] if line.strip().startswith("|") else []
        if not row:
            header = []
        elif not header:
            header = row
        elif not set(line.strip()) <= set("|-: "):
            cells += [(cell, "Wilcoxon" in head) for head, cell in zip(header, row, strict=False)
                      if "/ Holm" in head and re.fullmatch(r"\S+ / \S+", cell)]
    return cells


def unpaired(text: str, rows: list[dict[str, object]]) -> list[str]:
    """The effects "+a % [l, u]", the pairs "p x ... Holm y" and the table cells "p / Holm" of a section
    that no one claim row of its reports has together (each number alone may still be some report value)."""
    flat = " ".join(line for line in text.split("\n") if not line.startswith("#"))
    found = [m.group(0) for m in _EFFECT.finditer(flat)
             if not any(_row_effect(r, *m.groups()) for r in rows)]
    found += [m.group(0) for m in _P_HOLM.finditer(flat)
              if not any(_row_p_holm(r, *m.groups()) for r in rows)]
    pair = {False: _row_p_holm, True: _row_rank_holm}
    return found + [cell for cell, rank in _table_pairs(text)
                    if not any(pair[rank](r, *cell.split(" / ")) for r in rows)]


def page_sections(page_text: str) -> list[tuple[str, int, str]]:
    """The page cut at its `## ` headings: (heading, first line number, text)."""
    out: list[tuple[str, int, str]] = []
    for i, line in enumerate(page_text.split("\n"), 1):
        if line.startswith("## "):
            out.append((line[3:], i, ""))
        if out:
            heading, start, text = out[-1]
            out[-1] = (heading, start, text + line + "\n")
    return out


def section_for(config: SectionsConfig, heading: str) -> Section | None:
    """The configured section whose heading start this heading has."""
    return next((s for s in config.sections if heading.startswith(s.heading)), None)


def unmatched(page_text: str, results: Path, config: SectionsConfig) -> list[str]:
    """Each quoted number that is neither a value of its section's reports nor allowed; an unconfigured
    section is an error too. Empty when the page quotes its reports."""
    problems: list[str] = []
    for heading, start, text in page_sections(page_text):
        section = section_for(config, heading)
        if section is None:
            problems.append(f"line {start}: section {heading!r} is not in {SECTIONS_FILE}")
            continue
        values = report_values(results, section.sources)
        for q in quotes(text, start):
            if q.text in section.allow or any(matches(q, v) for v in values):
                continue
            problems.append(f"line {q.line}: {q.text} ({heading[:40]}) is in none of {list(section.sources)}")
        problems += [f"section {heading[:40]!r}: {quoted!r} is no one claim of {list(section.sources)}"
                     for quoted in unpaired(text, report_rows(results, section.sources))
                     if quoted not in section.allow]
    return problems
