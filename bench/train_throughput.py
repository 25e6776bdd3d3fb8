"""Training throughput of batched runs: one run alone vs R runs trained as one batch (trainer.RunBatch).

For QMACN, CMARL and the random walk at the default profile's sizes (M=4, N=25, |B|=32, 8 episodes
side by side per run), side by side in one process and one torch thread, it measures for R = 1, 4, 10,
20 runs in a batch (QMACN's runs cycle through the four noise modes, so the batch also steps several
environment groups):
  rollout   seconds for one chunk (8 episodes of every run, epsilon-greedy, into the replay buffers),
  round     seconds for one update round of every run (Algorithm 1 lines 13-17, per_agent),
and derives the run-episodes per second with the paper's schedule (1 round per episode) and with 16
rounds per episode, the ratio to one run alone, and the projected wall time of the paper's main
experiment (6 benchmarks x 5 seeds x 10 000 episodes: 20 QMACN, 5 CMARL, 5 random-walk runs) with
``--jobs 2`` as qmacn-experiment plans it (batches of 10 QMACN runs, 3 + 2 CMARL, 3 + 2 random), assuming
each worker has a core to itself. QMACN is measured with each quantum simulator of ``--kernels``
(``native``: the C kernel, ``torch``: the fused torch engine), side by side in the same process; CMARL
and the random walk have no quantum network and are measured once. Prints a table and writes
bench/results/train_throughput.json.

    python bench/train_throughput.py [--config config/default.yaml] [--runs 1 4 10 20] [--rounds 3]
                                     [--kernels torch native]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from qmacn_ros.env.config import NOISE_MODES
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import RunBatch
from qmacn_ros.interface.profile import ProjectConfig, load_config


def measure(project, algo: str, runs: int, rounds: int) -> dict:
    """Seconds per rollout chunk and per update round of a batch of ``runs`` runs of ``algo``."""
    tc = project.training
    noises = [NOISE_MODES[i % len(NOISE_MODES)] if algo == "qmacn" else "none" for i in range(runs)]
    specs = [RunSpec(algo, algo, noise, i, 10_000) for i, noise in enumerate(noises)]
    with tempfile.TemporaryDirectory() as tmp:
        batch = RunBatch(project, specs, [Path(tmp) / str(i) for i in range(runs)])
        n = tc.parallel_episodes
        batch.train_chunk(0, n)  # fills every buffer beyond learning_starts (8 x 180 > 1000)
        start = time.process_time()
        batch.train_chunk(n, n) if algo == "random" else _rollout_only(batch, n)
        rollout_s = time.process_time() - start
        round_s = 0.0
        if algo != "random":
            rngs = [np.random.default_rng(i) for i in range(runs)]
            members = list(range(runs))
            batch._update(1, rngs, members)  # warm-up
            start = time.process_time()
            batch._update(rounds, rngs, members)
            round_s = (time.process_time() - start) / rounds
    return {"algo": algo, "runs": runs, "rollout_chunk_s": rollout_s, "update_round_s": round_s,
            "episodes_per_chunk": n}


def _rollout_only(batch: RunBatch, n: int) -> None:
    """A chunk's rollout without its update rounds (updates_per_episode = 0 for this chunk)."""
    saved = batch._update
    batch._update = lambda rounds, rngs, members: [[] for _ in members]  # type: ignore[method-assign]
    try:
        batch.train_chunk(n, n)
    finally:
        batch._update = saved  # type: ignore[method-assign]


def rates(row: dict, rounds_per_episode: int) -> float:
    """Run-episodes per second of the batch for a schedule of ``rounds_per_episode``."""
    n, r = row["episodes_per_chunk"], row["runs"]
    return n * r / (row["rollout_chunk_s"] + n * rounds_per_episode * row["update_round_s"])


def with_kernel(project: ProjectConfig, kernel: str) -> ProjectConfig:
    """``project`` with both quantum networks on simulator ``kernel``."""
    return dataclasses.replace(project, actor=dataclasses.replace(project.actor, kernel=kernel),
                               critic=dataclasses.replace(project.critic, kernel=kernel))


def projected_main_experiment_s(rows: list[dict], rounds_per_episode: int, jobs: int = 2) -> float:
    """Wall time of 20 QMACN + 5 CMARL + 5 random 10k-episode runs in the batches qmacn-experiment plans
    for ``jobs`` workers (2 x 10 QMACN, 3 + 2 CMARL, 3 + 2 random), packed longest first."""
    def rate(algo: str, runs: int) -> float:
        candidates = [r for r in rows if r["algo"] == algo]
        best = min(candidates, key=lambda r: (abs(r["runs"] - runs), r["runs"]))
        return rates(best, rounds_per_episode)

    batches = [("qmacn", 10), ("qmacn", 10), ("cmarl", 3), ("cmarl", 2), ("random", 3), ("random", 2)]
    durations = sorted((10_000 * k / rate(a, k) for a, k in batches), reverse=True)
    workers = [0.0] * jobs
    for d in durations:
        workers[workers.index(min(workers))] += d
    return max(workers)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default="config/default.yaml")
    ap.add_argument("--runs", type=int, nargs="+", default=[1, 4, 10, 20])
    ap.add_argument("--rounds", type=int, default=3, help="timed update rounds per batch size")
    ap.add_argument("--kernels", nargs="+", default=["torch", "native"], choices=["torch", "native"],
                    help="quantum simulators to measure QMACN with, side by side")
    ap.add_argument("--out", default="bench/results/train_throughput.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    base = load_config(args.config)
    rows = []
    plans = [("qmacn", k) for k in args.kernels] + [("cmarl", None), ("random", None)]
    for algo, kernel in plans:
        project = with_kernel(base, kernel) if kernel else base
        for runs in args.runs:
            row = measure(project, algo, runs, args.rounds)
            row["kernel"] = kernel
            row["run_episodes_per_s"] = rates(row, 1)
            row["run_episodes_per_s_16_rounds"] = rates(row, 16)
            alone = next(r for r in [*rows, row]
                         if r["algo"] == algo and r["kernel"] == kernel and r["runs"] == min(args.runs))
            row["speedup_vs_alone"] = row["run_episodes_per_s"] / alone["run_episodes_per_s"]
            row["speedup_vs_alone_16_rounds"] = (row["run_episodes_per_s_16_rounds"]
                                                 / alone["run_episodes_per_s_16_rounds"])
            rows.append(row)
            label = f"{algo}/{kernel}" if kernel else algo
            print(f"{label:14} R={runs:<3} rollout chunk {row['rollout_chunk_s']:7.2f} s  round "
                  f"{row['update_round_s'] * 1e3:8.1f} ms  run-ep/s {row['run_episodes_per_s']:7.1f} "
                  f"(x{row['speedup_vs_alone']:5.2f})  16 rounds: {row['run_episodes_per_s_16_rounds']:6.1f} "
                  f"(x{row['speedup_vs_alone_16_rounds']:5.2f})", flush=True)
    projections = {}
    for kernel in args.kernels:
        mine = [r for r in rows if r["algo"] != "qmacn" or r["kernel"] == kernel]
        projections[kernel] = {"paper_schedule": projected_main_experiment_s(mine, 1),
                               "16_rounds": projected_main_experiment_s(mine, 16)}
        p = projections[kernel]
        print(f"\nQMACN on {kernel}: main experiment (20 QMACN + 5 CMARL + 5 random x 10 000 episodes, "
              f"--jobs 2), projected: {p['paper_schedule'] / 60:.0f} min (1 round/episode), "
              f"{p['16_rounds'] / 3600:.1f} h (16 rounds/episode)")
    for runs in args.runs:
        by_kernel = {r["kernel"]: r for r in rows if r["algo"] == "qmacn" and r["runs"] == runs}
        if {"torch", "native"} <= by_kernel.keys():
            t, n = by_kernel["torch"], by_kernel["native"]
            rounds_x = t["update_round_s"] / n["update_round_s"]
            rollout_x = t["rollout_chunk_s"] / n["rollout_chunk_s"]
            print(f"QMACN R={runs:<3} native / torch: update round x{rounds_x:.2f} faster, rollout "
                  f"x{rollout_x:.2f}, run-ep/s x{n['run_episodes_per_s'] / t['run_episodes_per_s']:.2f}")
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    buffer_bytes = 20 * project.training.buffer_capacity * (4 * (2 * 200 + 2 * 28 + 1) + 8 * 4 + 1)
    print(f"peak RSS of this process {peak_rss / 2**30:.2f} GiB (buffers only partly filled); full replay "
          f"buffers of a 20-run batch: {buffer_bytes / 2**30:.2f} GiB")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({
        "bench": "train_throughput", "date_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "torch_threads": torch.get_num_threads(), "load_average": list(os.getloadavg())},
        "versions": {"python": platform.python_version(), "torch": torch.__version__,
                     "numpy": np.__version__},
        "config": args.config, "notes": "process CPU seconds (time.process_time), one torch thread",
        "rows": rows, "projected_main_experiment_s": projections,
        "peak_rss_bytes": peak_rss, "full_buffers_20_runs_bytes": buffer_bytes,
        "goal_met": {kernel: {
            "qmacn_R20_10x": next((r["speedup_vs_alone"] >= 10 for r in rows if r["algo"] == "qmacn"
                                   and r["kernel"] == kernel and r["runs"] == 20), None),
            "main_le_60_min": p["paper_schedule"] <= 3600,
            "main_16_rounds_le_4_h": p["16_rounds"] <= 4 * 3600}
            for kernel, p in projections.items()},
    }, indent=2))


if __name__ == "__main__":
    main()
