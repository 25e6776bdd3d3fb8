"""Grouping the runs of an experiment plan into batches that train together (trainer.train_batch).

Runs are compatible when :func:`~qmacn_ros.experiments.trainer.batch_key` says so (same algorithm,
network shapes, length and training config up to the actor learning rate; the training noise may
differ). ``--batch-runs auto`` puts every compatible run into one batch, split into ``jobs`` parts so
that every worker gets a share of the expensive groups, and into more parts where one batch would
not fit the memory budget; ``--batch-runs R`` makes batches of at most R runs; 1 trains run by run.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

from qmacn_ros.experiments.plan import run_cost
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import batch_key, run_config
from qmacn_ros.interface.profile import ProjectConfig

#: share of the machine's memory that all workers' batches together may use
MEMORY_SHARE = 0.5
#: networks, optimizers, environments and activations of one run, besides its replay buffer (bytes)
RUN_OVERHEAD_BYTES = 64 << 20


def run_bytes(project: ProjectConfig, spec: RunSpec) -> int:
    """Memory of one run inside a batch: its replay buffer (float32 states/observations) + overhead."""
    if spec.algo == "random":
        return RUN_OVERHEAD_BYTES
    cfg = run_config(project, spec)
    w, obs_dim, state_dim = cfg.env.world, cfg.env.obs_dim, cfg.env.state_dim
    per_transition = 4 * (2 * state_dim + 2 * w.n_uavs * obs_dim + 1) + 8 * w.n_uavs + 1
    return cfg.training.buffer_capacity * per_transition + RUN_OVERHEAD_BYTES


def machine_memory_bytes() -> int:
    """Physical memory of this machine (bytes)."""
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def plan_batches(project: ProjectConfig, specs: Sequence[RunSpec], batch_runs: int | None, jobs: int,
                 memory_bytes: int | None = None) -> list[list[RunSpec]]:
    """Batches of compatible runs, most expensive first (QMACN, then CMARL, then the random walk).

    ``batch_runs`` None = auto (see the module docstring), else the largest batch size.
    """
    groups: dict[tuple, list[RunSpec]] = {}
    for spec in specs:
        groups.setdefault(batch_key(project, spec), []).append(spec)
    budget = MEMORY_SHARE * (memory_bytes or machine_memory_bytes()) / max(1, jobs)
    batches: list[list[RunSpec]] = []
    for members in groups.values():
        fit = max(1, int(budget // run_bytes(project, members[0])))
        if batch_runs is None:
            size = min(fit, math.ceil(len(members) / min(jobs, len(members))))
        else:
            size = batch_runs
        parts = math.ceil(len(members) / size)
        size = math.ceil(len(members) / parts)  # balanced parts
        batches += [members[i:i + size] for i in range(0, len(members), size)]
    return sorted(batches, key=lambda b: (run_cost(b[0].algo), -len(b)))


def batch_label(batch: Sequence[RunSpec]) -> str:
    """e.g. 'qmacn x10 (qmacn s0..4, qmacn_dual s0..4)'."""
    names: dict[str, list[int]] = {}
    for s in batch:
        names.setdefault(s.name, []).append(s.seed)
    parts = ", ".join(f"{n} s{min(v)}..{max(v)}" if len(v) > 1 else f"{n} s{v[0]}" for n, v in names.items())
    return f"{batch[0].algo} x{len(batch)} ({parts})"
