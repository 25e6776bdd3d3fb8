"""The list of runs of qmacn-experiment (paper section 6) and the --quick profile."""

from __future__ import annotations

import dataclasses

from qmacn_ros.config import ProjectConfig
from qmacn_ros.configuration import replace
from qmacn_ros.experiments.runs import RunSpec

# benchmark -> (algorithm, training noise) (paper Table "Comparative Analysis of QMACN")
BENCHMARKS = {
    "qmacn": ("qmacn", "none"),
    "qmacn_state": ("qmacn", "state"),
    "qmacn_action": ("qmacn", "action"),
    "qmacn_dual": ("qmacn", "dual"),
    "cmarl": ("cmarl", "none"),
    "random": ("random", "none"),
}
LABELS = {
    "qmacn": "QMACN",
    "qmacn_state": "QMACN w/ state noise",
    "qmacn_action": "QMACN w/ action noise",
    "qmacn_dual": "QMACN w/ dual noise",
    "cmarl": "CMARL",
    "random": "Random walk",
}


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


def hidden_name(h: int) -> str:
    return f"cmarl_h{h}"


def lr_name(lr: float) -> str:
    return f"qmacn_lr{lr:g}"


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
        algo, noise = BENCHMARKS[name]
        specs += [RunSpec(name, algo, noise, s, ex.episodes) for s in seeds]  # type: ignore[arg-type]
    for lr in ex.learning_rates:
        if lr != project.training.lr_actor:
            specs += [RunSpec(lr_name(lr), "qmacn", "none", s, ex.episodes, lr_actor=lr) for s in seeds]
    for h in ex.hidden_sweep:
        specs += [RunSpec(hidden_name(h), "cmarl", "none", s, ex.episodes, classical_hidden=h) for s in seeds]
    cost = {"qmacn": 0, "cmarl": 1, "random": 2}
    return sorted(specs, key=lambda s: (s.seed, cost[s.algo]))
