"""The list of runs of qmacn-experiment (paper section 6) and the --quick profile."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.interface.benchmarks import BENCHMARKS, LABELS
from qmacn_ros.interface.profile import ProjectConfig
from qmacn_ros.learning.algorithms import recipe
from qmacn_ros.schema import replace


def quick_profile(project: ProjectConfig) -> ProjectConfig:
    """Shrink the profile as ``experiment.quick`` says (episode length, users, studies, inference)."""
    q, ex = project.experiment.quick, project.experiment
    world = replace(project.env.world, "env.world", episode_s=q.episode_s, n_users=q.n_users)
    env = replace(project.env, "env", world=world)
    training = replace(
        project.training,
        "training",
        learning_starts=min(q.learning_starts, project.training.buffer_capacity),
        parallel_episodes=q.parallel_episodes,
        checkpoint_every=max(1, q.episodes // 2),
    )
    experiment = replace(
        ex,
        "experiment",
        episodes=q.episodes,
        seeds=q.seeds,
        hidden_sweep=list(q.hidden_sweep),
        learning_rates=list(q.learning_rates),
        inference_episodes=q.inference_episodes,
    )
    return dataclasses.replace(project, env=env, training=training, experiment=experiment)


#: run names of the width sweep (CMARL at width W: "cmarl_wW", like the benchmark cmarl_w64) and the lr study
HIDDEN_PREFIX, LR_PREFIX = "cmarl_w", "qmacn_lr"
#: the width sweep's run-name prefix before it was renamed (archives packed then hold runs/cmarl_hW)
OLD_HIDDEN_PREFIX = "cmarl_h"


def hidden_name(h: int) -> str:
    return f"{HIDDEN_PREFIX}{h}"


def rename_old_run_folders(root: Path) -> None:
    """Give run folders of an experiment folder written before the width sweep's rename their current
    names (runs/cmarl_hW -> runs/cmarl_wW; the same runs, only the name changed)."""
    for old in sorted((Path(root) / "runs").glob(f"{OLD_HIDDEN_PREFIX}*")):
        width = old.name[len(OLD_HIDDEN_PREFIX):]
        if width.isdigit() and not (old.parent / hidden_name(int(width))).exists():
            old.rename(old.parent / hidden_name(int(width)))


def lr_name(lr: float) -> str:
    return f"{LR_PREFIX}{lr:g}"


def run_label(name: str) -> str:
    """The report's label of a run name: a benchmark's label, or the study a width / lr run belongs to."""
    if name in LABELS:
        return LABELS[name]
    for prefix, label in ((HIDDEN_PREFIX, "CMARL, hidden width {}"), (LR_PREFIX, "QMACN, actor lr {}")):
        if name.startswith(prefix):
            return label.format(name[len(prefix):])
    return name


def experiment_plan(project: ProjectConfig) -> list[RunSpec]:
    """Every run: benchmarks x seeds, the CMARL hidden-size sweep and the learning-rate study (ideal env).

    The learning rate equal to ``training.lr_actor`` is the main QMACN run and is not repeated.
    Ordered seed by seed (an interrupted experiment leaves whole seeds), the longest (QMACN) runs
    first within a seed.
    """
    ex = project.experiment
    seeds = [ex.seed_base + k for k in range(ex.seeds)]
    specs: list[RunSpec] = []
    for name in ex.benchmarks:
        b = BENCHMARKS[name]
        specs += [RunSpec(name, b.algo, b.noise, s, ex.episodes, classical_hidden=b.classical_hidden,
                          regime=b.regime, critic_input=b.critic_input) for s in seeds]
    for lr in ex.learning_rates:
        if lr != project.training.lr_actor:
            specs += [RunSpec(lr_name(lr), "qmacn", "none", s, ex.episodes, lr_actor=lr) for s in seeds]
    for h in ex.hidden_sweep:   # a width that is also a benchmark (cmarl_w64) is that benchmark's run
        if hidden_name(h) not in ex.benchmarks:
            specs += [RunSpec(hidden_name(h), "cmarl", "none", s, ex.episodes, classical_hidden=h)
                      for s in seeds]
    return sorted(specs, key=lambda s: (s.seed, run_cost(s.algo)))


def run_cost(algo: str) -> int:
    """Order of expense: quantum critics, quantum actors, classical, the random walk."""
    if algo == "random":
        return 3
    r = recipe(algo)
    return 0 if r.critic == "quantum" else 1 if r.actor == "quantum" else 2
