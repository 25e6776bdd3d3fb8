"""qmacn-experiment: every run of the paper's section 6, then the figures and DIR/results.md.

    qmacn-experiment --config config/default.yaml --out experiments/main --seeds 5 --jobs 2
    qmacn-experiment --config config/default.yaml --out /tmp/smoke --quick

Runs go to DIR/runs/<name>/seed<k>/; a second call with the same DIR resumes: finished runs are
skipped, interrupted ones continue from their last checkpoint.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import signal
import sys
from pathlib import Path

from qmacn_ros.config import ProjectConfig, config_dict, load_config
from qmacn_ros.configuration import ConfigError, replace
from qmacn_ros.experiments.arguments import positive_int
from qmacn_ros.experiments.plan import experiment_plan, quick_profile
from qmacn_ros.experiments.report import write_report
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import train


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qmacn-experiment", description=__doc__.split("\n")[0])
    p.add_argument("--config", required=True, help="profile YAML (e.g. config/default.yaml)")
    p.add_argument("--out", required=True, help="experiment folder (resumed when it exists)")
    p.add_argument("--quick", action="store_true", help="tiny version of everything (experiment.quick)")
    p.add_argument("--seeds", type=positive_int, default=None, help="default: experiment.seeds")
    p.add_argument("--episodes", type=positive_int, default=None, help="default: experiment.episodes")
    p.add_argument("--jobs", type=positive_int, default=None, help="parallel runs (default: CPU count)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--report-only", action="store_true", help="only redo figures and results.md")
    return p


def _job(project: ProjectConfig, spec: RunSpec, root: str, position: int | None) -> str:
    outcome = train(project, spec, spec.directory(Path(root)), progress_position=position)
    return str(outcome.directory)


def _job_star(args: tuple) -> str:
    return _job(*args)


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def _run_pool(project: ProjectConfig, specs: list[RunSpec], root: Path, jobs: int, progress: bool) -> None:
    """Runs in ``jobs`` worker processes; SIGTERM or Ctrl-C stops the workers (runs resume next time)."""
    ctx = multiprocessing.get_context("spawn")
    work = [(project, spec, str(root), i % jobs if progress else None) for i, spec in enumerate(specs)]
    previous = signal.signal(signal.SIGTERM, _interrupt)
    pool = ctx.Pool(jobs)
    try:
        for _ in pool.imap_unordered(_job_star, work):
            pass
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
        signal.signal(signal.SIGTERM, previous)


def resolve(args: argparse.Namespace) -> ProjectConfig:
    project = load_config(args.config)
    if args.quick:
        project = quick_profile(project)
    changes = {}
    if args.seeds is not None:
        changes["seeds"] = args.seeds
    if args.episodes is not None:
        changes["episodes"] = args.episodes
    if changes:
        project = dataclasses.replace(
            project, experiment=replace(project.experiment, "experiment", **changes)
        )
    return project


def _check_folder(root: Path, project: ProjectConfig) -> None:
    """An existing experiment folder must hold the same profile (else resuming would mix results)."""
    stamp = root / "experiment.json"
    current = json.loads(json.dumps(config_dict(project)))
    if stamp.exists():
        previous = json.loads(stamp.read_text()).get("config")
        if previous is not None and previous != current:
            raise ConfigError("", f"{root} holds an experiment with another configuration; use a new --out")
    root.mkdir(parents=True, exist_ok=True)
    stamp.write_text(json.dumps({"config": current}, indent=1))


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        project = resolve(args)
        root = Path(args.out)
        _check_folder(root, project)
    except ConfigError as exc:
        print(f"qmacn-experiment: error: {exc}", file=sys.stderr)
        return 2
    specs = experiment_plan(project)
    if not args.report_only:
        jobs = args.jobs or multiprocessing.cpu_count()
        print(f"{len(specs)} runs, {jobs} in parallel, into {root}", file=sys.stderr)
        if jobs == 1:
            for spec in specs:
                _job(project, spec, str(root), None if args.no_progress else 0)
        else:
            _run_pool(project, specs, root, jobs, not args.no_progress)
    path = write_report(project, specs, root)
    print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
