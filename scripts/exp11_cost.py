#!/usr/bin/env python3
"""CPU cost per training episode and per evaluation episode of an experiment profile's benchmarks.

Each benchmark trains a batch of R runs (seeds experiment.seed_base ...) as qmacn-experiment would, for a
few chunks of training.parallel_episodes episodes with their update rounds, and evaluates its first run's
networks greedily; process CPU time, one torch thread. Experiment 11's episode count comes from these
numbers (docs/results/scale_5seeds/PLAN.md). Nothing is written.

    python scripts/exp11_cost.py docs/results/scale_5seeds/m16/profile.yaml --runs 3 --chunks 3 --eval 16
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import torch

from qmacn_ros.experiments.plan import experiment_plan
from qmacn_ros.experiments.trainer import RunBatch, evaluate
from qmacn_ros.interface.profile import load_config
from qmacn_ros.quantum.native import resolve_kernel
from qmacn_ros.schema import replace
from qmacn_ros.seeding import EVAL_ACTION, EVAL_EPISODE, derive_seed


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("profile")
    ap.add_argument("--runs", type=int, default=3, help="runs per batch (the plan's batch size)")
    ap.add_argument("--chunks", type=int, default=3, help="chunks of parallel_episodes episodes to time")
    ap.add_argument("--eval", type=int, default=16, help="greedy evaluation episodes to time (0: none)")
    ap.add_argument("--benchmarks", help="comma-separated (default: the profile's)")
    args = ap.parse_args(argv)
    project = load_config(args.profile)
    project = dataclasses.replace(project, actor=resolve_kernel(project.actor),
                                  critic=resolve_kernel(project.critic))
    names = args.benchmarks.split(",") if args.benchmarks else list(project.experiment.benchmarks)
    ex = replace(project.experiment, "experiment", seeds=args.runs, benchmarks=names, hidden_sweep=[],
                 learning_rates=[])
    project = dataclasses.replace(project, experiment=ex)
    torch.set_num_threads(project.training.torch_threads)
    plan, chunk = experiment_plan(project), project.training.parallel_episodes
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            specs = [s for s in plan if s.name == name]
            batch = RunBatch(project, specs, [Path(tmp) / name / str(s.seed) for s in specs])
            cpu = []
            for c in range(args.chunks):
                start = time.process_time()
                batch.train_chunk(c * chunk, chunk)
                cpu.append(time.process_time() - start)
            later = cpu[1:] or cpu
            row = {"runs": len(specs), "chunk_cpu_s": [round(x, 2) for x in cpu],
                   "train_cpu_s_per_run_episode": round(sum(later) / len(later) / (chunk * len(specs)), 4)}
            if args.eval:
                run = batch.runs[0]
                seeds = [derive_seed(run.spec.seed, EVAL_EPISODE, i) for i in range(args.eval)]
                start = time.process_time()
                evaluate(run.cfg.env, run.actors, seeds, derive_seed(run.spec.seed, EVAL_ACTION, 1),
                         min(4 * chunk, args.eval))
                row["eval_cpu_s_per_episode"] = round((time.process_time() - start) / args.eval, 4)
            print(name, json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
