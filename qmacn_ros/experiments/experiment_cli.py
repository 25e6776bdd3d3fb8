"""qmacn-experiment: every run of the paper's section 6, then the figures and DIR/results.md.

    qmacn-experiment --config config/default.yaml --out experiments/main --seeds 5 --jobs 2
    qmacn-experiment --config config/default.yaml --out /tmp/smoke --quick
    qmacn-experiment --config config/scale16.yaml --out /tmp/smoke16 --quick --users 50
    qmacn-experiment --config config/default.yaml --out DIR --backend ray --ray-address HOST:6379

Runs go to DIR/runs/<name>/seed<k>/; a second call with the same DIR resumes: finished runs are
skipped, interrupted ones continue from their last checkpoint. Compatible runs train as one batch
(--batch-runs, experiments/batching.py); batches run in --jobs worker processes, or as Ray tasks.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import signal
import sys
from pathlib import Path

from qmacn_ros.experiments.arguments import add_scale_arguments, positive_int
from qmacn_ros.experiments.batching import batch_label, plan_batches
from qmacn_ros.experiments.plan import experiment_plan, quick_profile
from qmacn_ros.experiments.report import write_report
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import complete_evaluations, train_batch
from qmacn_ros.interface.profile import ProjectConfig, config_dict, load_config
from qmacn_ros.interface.scale import scaled
from qmacn_ros.quantum.native import resolve_kernel
from qmacn_ros.schema import ConfigError, replace

BACKENDS = ("local", "ray")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qmacn-experiment", description=__doc__.split("\n")[0])
    p.add_argument("--config", required=True, help="profile YAML (e.g. config/default.yaml)")
    p.add_argument("--out", required=True, help="experiment folder (resumed when it exists)")
    p.add_argument("--quick", action="store_true", help="tiny version of everything (experiment.quick)")
    p.add_argument("--seeds", type=positive_int, default=None, help="default: experiment.seeds")
    p.add_argument("--episodes", type=positive_int, default=None, help="default: experiment.episodes")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="parallel batches: worker processes, or the CPUs of a local Ray (default: CPU count)")
    p.add_argument("--batch-runs", type=batch_runs_arg, default=None, metavar="auto|R",
                   help="runs per batch: auto (default: every compatible run, split over --jobs and "
                        "sized to memory), or at most R (1 = run by run)")
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local worker processes, or Ray tasks (a local Ray, or --ray-address)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="join this Ray cluster (ray start --head ...) instead of starting a local Ray")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--report-only", action="store_true", help="only redo figures and results.md")
    add_scale_arguments(p)
    return p


def batch_runs_arg(text: str) -> int | None:
    """--batch-runs: 'auto' (None) or a positive integer."""
    return None if text == "auto" else positive_int(text)


def _run_batch(project: ProjectConfig, batch: list[RunSpec], root: str, position: int | None) -> list[str]:
    directories = [spec.directory(Path(root)) for spec in batch]
    train_batch(project, batch, directories, progress_position=position)
    return [str(d) for d in directories]


def _run_batch_star(args: tuple) -> list[str]:
    return _run_batch(*args)


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def run_local(project: ProjectConfig, batches: list[list[RunSpec]], root: Path, jobs: int,
              progress: bool) -> None:
    """Batches in ``jobs`` worker processes (in this process for 1); SIGTERM or Ctrl-C stops the
    workers (runs resume next time)."""
    if jobs == 1 or len(batches) == 1:
        for batch in batches:
            _run_batch(project, batch, str(root), 0 if progress else None)
        return
    ctx = multiprocessing.get_context("spawn")
    work = [(project, batch, str(root), i % jobs if progress else None) for i, batch in enumerate(batches)]
    previous = signal.signal(signal.SIGTERM, _interrupt)
    pool = ctx.Pool(min(jobs, len(batches)))
    try:
        for _ in pool.imap_unordered(_run_batch_star, work):
            pass
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()
        signal.signal(signal.SIGTERM, previous)


def run_ray(project: ProjectConfig, batches: list[list[RunSpec]], root: Path, jobs: int,
            address: str | None) -> None:
    """Each batch a Ray task (one CPU): on a local Ray with ``jobs`` CPUs, or on the cluster at
    ``address``. The run folders must be on storage that every Ray node sees (docs/training.md)."""
    import ray

    ray.init(address=address, num_cpus=None if address else jobs, include_dashboard=False,
             log_to_driver=True, ignore_reinit_error=True)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_run_batch)
        pending = {task.remote(project, batch, str(root), None): batch for batch in batches}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            batch = pending.pop(ready[0])
            ray.get(ready[0])
            print(f"done: {batch_label(batch)}", file=sys.stderr)
    finally:
        ray.shutdown()


def resolve(args: argparse.Namespace) -> ProjectConfig:
    project = load_config(args.config)
    if args.quick:
        project = quick_profile(project)
    project = scaled(project, args.uavs, args.users)  # after --quick: the flags win over experiment.quick
    changes = {}
    if args.seeds is not None:
        changes["seeds"] = args.seeds
    if args.episodes is not None:
        changes["episodes"] = args.episodes
    if changes:
        project = dataclasses.replace(
            project, experiment=replace(project.experiment, "experiment", **changes)
        )
    # the recorded profile names the engine that runs (auto differs between machines)
    return dataclasses.replace(project, actor=resolve_kernel(project.actor),
                               critic=resolve_kernel(project.critic))


#: experiment fields whose growth only adds runs to the plan (the runs already made stay the same runs)
PLAN_LISTS = ("benchmarks", "hidden_sweep", "learning_rates")


def extends(previous: dict, current: dict) -> bool:
    """Whether profile ``current`` equals ``previous`` but for more runs in the plan: more benchmarks,
    widths or learning rates (``PLAN_LISTS``, supersets) or more seeds from the same ``seed_base``."""
    old, new = dict(previous.get("experiment", {})), dict(current.get("experiment", {}))
    if {k: v for k, v in previous.items() if k != "experiment"} != \
            {k: v for k, v in current.items() if k != "experiment"}:
        return False
    if not all(set(old.pop(k, [])) <= set(new.pop(k, [])) for k in PLAN_LISTS):
        return False
    if old.pop("seeds", 0) > new.pop("seeds", 0):
        return False
    return old == new


def with_engine_of_old_folders(previous: dict | None) -> dict | None:
    """Folders written before the networks' ``kernel`` key existed ran the torch engine, and those written
    before ``readout_error`` existed had none (0)."""
    if previous is None:
        return None
    old = {"kernel": "torch", "readout_error": 0.0}
    return {k: ({**old, **v} if k in ("actor", "critic") and isinstance(v, dict) else v)
            for k, v in previous.items()}


def _check_folder(root: Path, project: ProjectConfig) -> None:
    """An existing experiment folder must hold the same profile, or one that this profile only extends
    by more runs (:func:`extends`); anything else would mix results."""
    stamp = root / "experiment.json"
    current = json.loads(json.dumps(config_dict(project)))
    if stamp.exists():
        previous = with_engine_of_old_folders(json.loads(stamp.read_text()).get("config"))
        if previous is not None and previous != current and not extends(previous, current):
            raise ConfigError("", f"{root} holds an experiment with another configuration; use a new --out")
        if previous is not None and previous != current:
            print(f"{root}: the plan grows (the runs already there are kept)", file=sys.stderr)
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
        batches = plan_batches(project, specs, args.batch_runs, jobs)
        print(f"{len(specs)} runs in {len(batches)} batches, {jobs} in parallel ({args.backend}), "
              f"into {root}", file=sys.stderr)
        for batch in batches:
            print(f"  {batch_label(batch)}", file=sys.stderr)
        if args.backend == "ray":
            run_ray(project, batches, root, jobs, args.ray_address)
        else:
            run_local(project, batches, root, jobs, not args.no_progress)
    for spec in specs:
        complete_evaluations(project, spec, spec.directory(root))
    path = write_report(project, specs, root)
    print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
