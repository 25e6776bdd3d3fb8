"""qmacn-results: an experiment's raw data committed, its reports rebuilt, the findings table generated.

    qmacn-results pack EXPERIMENT_DIR docs/results/NAME     # after qmacn-experiment: NAME/raw.tar.xz
    qmacn-results rebuild docs/results/NAME                 # NAME/results.md, report.json, figures/
    qmacn-results rebuild-all [docs/results]                # every report and schedule study
    qmacn-results unpack docs/results/NAME EXPERIMENT_DIR   # to grow an experiment in a later session
    qmacn-results schedule docs/results/schedule            # an update-schedule study's report
    qmacn-results greedy EXPERIMENT_DIR [--json OUT]        # greedy trained vs untrained per run
    qmacn-results findings [--check]                        # docs/results.md's findings table

Details: qmacn_ros.experiments.archive, .schedule_study, .greedy_table, .findings; docs/results.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from qmacn_ros.experiments import archive, findings, greedy_table, schedule_study
from qmacn_ros.schema import ConfigError

RESULTS = Path("docs/results")
PAGE = Path("docs/results.md")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="qmacn-results", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("pack", help="store the raw data of an experiment folder")
    p.add_argument("experiment", type=Path)
    p.add_argument("dest", type=Path)
    r = sub.add_parser("rebuild", help="results.md, report.json and figures/ again from the stored raw data")
    r.add_argument("dest", type=Path)
    a = sub.add_parser("rebuild-all", help="rebuild every report and schedule study under a folder")
    a.add_argument("root", type=Path, nargs="?", default=RESULTS)
    u = sub.add_parser("unpack", help="restore the finished runs into a new experiment folder to grow it")
    u.add_argument("dest", type=Path)
    u.add_argument("experiment", type=Path)
    s = sub.add_parser("schedule", help="an update-schedule study's results.md and schedule.json")
    s.add_argument("study", type=Path, help="folder with one uN/ subfolder per schedule")
    g = sub.add_parser("greedy", help="greedy reward of the trained vs the untrained fleet per run")
    g.add_argument("experiment", type=Path)
    g.add_argument("--json", type=Path, help="also write the table as JSON here")
    f = sub.add_parser("findings", help="write docs/results.md's findings table from the committed reports")
    f.add_argument("--results", type=Path, default=RESULTS, help=f"reports folder (default {RESULTS})")
    f.add_argument("--page", type=Path, default=PAGE, help=f"the page to update (default {PAGE})")
    f.add_argument("--check", action="store_true", help="only check that the page is current (exit 1 if not)")
    return ap


def _findings(args: argparse.Namespace) -> int:
    table = findings.render(args.results, findings.load_findings(args.results / findings.FINDINGS_FILE))
    if args.check:
        if findings.page_table(args.page) != table:
            print(f"{args.page}: the findings table is stale: run qmacn-results findings", file=sys.stderr)
            return 1
        return 0
    changed = findings.update_page(args.page, table)
    print(f"{args.page}: findings table {'updated' if changed else 'already up to date'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        if args.command == "pack":
            archive.pack(args.experiment, args.dest)
        elif args.command == "rebuild":
            archive.rebuild(args.dest)
        elif args.command == "rebuild-all":
            archive.rebuild_all(args.root)
        elif args.command == "unpack":
            archive.unpack(args.dest, args.experiment)
        elif args.command == "schedule":
            schedule_study.build(args.study)
        elif args.command == "greedy":
            lines, table = greedy_table.greedy_table(args.experiment)
            print("\n".join(lines))
            if args.json:
                args.json.write_text(json.dumps(table, indent=2))
        else:
            return _findings(args)
    except ConfigError as exc:
        print(f"qmacn-results: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
