"""One offline training run (Algorithm 1 lines 1-19) with exact resume, then its evaluations.

Episodes are simulated ``training.parallel_episodes`` at a time (one batched env); after each such
chunk of n episodes the learner does ``n * training.updates_per_episode`` update rounds once D
holds ``training.learning_starts`` transitions. Every random draw comes from a stream derived from
(seed, chunk) so a run resumed from a checkpoint continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from qmacn_ros.config import ProjectConfig, config_dict
from qmacn_ros.configuration import replace
from qmacn_ros.env import MobileAccessEnv, with_noise
from qmacn_ros.experiments.rollout import EPISODE_METRICS, evaluate, run_episodes
from qmacn_ros.experiments.runs import (
    ACTION,
    EVAL_ACTION,
    EVAL_EPISODE,
    TRAIN_EPISODE,
    UPDATE,
    RunSpec,
    derive_seed,
)
from qmacn_ros.learning import (
    CTDELearner,
    NetworkSizes,
    ReplayBuffer,
    act,
    build_networks,
    checkpoint_dict,
    load_checkpoint,
    parameter_counts,
    save_checkpoint,
)

CSV_COLUMNS = ("episode", *EPISODE_METRICS, "epsilon", "critic_loss", "actor_loss", "updates")


@dataclass(frozen=True)
class RunOutcome:
    directory: Path
    completed: bool  # False: stopped early by ``stop_after_episodes``
    episodes_done: int


def run_config(project: ProjectConfig, spec: RunSpec) -> ProjectConfig:
    """The profile of one run: training noise and the spec's overrides applied."""
    training = project.training
    if spec.lr_actor is not None:
        training = replace(training, "training", lr_actor=spec.lr_actor)
    if spec.classical_hidden is not None:
        training = replace(training, "training", classical_hidden=spec.classical_hidden)
    return ProjectConfig(
        env=with_noise(project.env, spec.noise),
        actor=project.actor,
        critic=project.critic,
        training=training,
        experiment=project.experiment,
    )


class _Run:
    """State of one run in progress (networks, buffer, CSV)."""

    def __init__(self, project: ProjectConfig, spec: RunSpec, directory: Path) -> None:
        self.cfg = run_config(project, spec)
        self.spec, self.dir = spec, directory
        tc = self.cfg.training
        probe = MobileAccessEnv(self.cfg.env, batch_size=1)
        self.steps = probe.steps_per_episode
        self.sizes = NetworkSizes(probe.n_uavs, probe.obs_dim, probe.state_dim, probe.n_actions)
        self.learner: CTDELearner | None = None
        self.buffer: ReplayBuffer | None = None
        if spec.algo != "random":
            actors, critic = build_networks(
                spec.algo, self.cfg.actor, self.cfg.critic, tc, self.sizes, spec.seed
            )
            self.learner = CTDELearner(actors, critic, tc)
            self.buffer = ReplayBuffer(
                tc.buffer_capacity,
                self.sizes.state_dim,
                self.sizes.n_uavs,
                self.sizes.obs_dim,
                seed=spec.seed,
                n_actions=self.sizes.n_actions,
            )

    @property
    def actors(self) -> list | None:
        return None if self.learner is None else self.learner.actors

    def checkpoint(self, episodes_done: int, with_buffer: bool) -> dict[str, Any]:
        progress = {
            "episodes_done": episodes_done,
            "episodes": self.spec.episodes,
            "name": self.spec.name,
            "noise": self.spec.noise,
            "seed": self.spec.seed,
        }
        rng = {"scheme": "derive_seed(seed, tag, chunk first episode)", "torch": torch.get_rng_state()}
        return checkpoint_dict(
            self.spec.algo,
            self.learner,
            config_dict(self.cfg),
            progress,
            rng,
            self.buffer if with_buffer else None,
        )

    def restore(self, data: dict[str, Any]) -> int:
        if data["algo"] != self.spec.algo or data["progress"].get("seed") != self.spec.seed:
            raise ValueError(f"{self.dir}: resume checkpoint belongs to another run")
        if self.learner is not None:
            self.learner.load_state_dict(data)
            assert self.buffer is not None
            self.buffer.load_state_dict(data["buffer"])
        torch.set_rng_state(data["rng"]["torch"])
        return int(data["progress"]["episodes_done"])

    def train_chunk(self, first: int, n: int) -> list[dict[str, float]]:
        """Episodes first .. first+n-1 side by side, then their update rounds; returns the CSV rows."""
        tc, seed = self.cfg.training, self.spec.seed
        env = MobileAccessEnv(self.cfg.env, batch_size=n)
        episode_seeds = [derive_seed(seed, TRAIN_EPISODE, first + b) for b in range(n)]
        action_rng = np.random.default_rng(derive_seed(seed, ACTION, first))
        update_rng = np.random.default_rng(derive_seed(seed, UPDATE, first))
        episodes = np.arange(first, first + n)

        def policy(obs: np.ndarray, t: int) -> np.ndarray:
            eps = np.array([tc.epsilon(int(e), t, self.steps) for e in episodes])
            return act(self.actors, obs, eps, action_rng, tc.action_selection, self.sizes.n_actions)

        def store(s, o, a, r, s2, o2, terminal, active) -> None:
            if self.buffer is not None:
                rows = np.flatnonzero(active)
                self.buffer.add(s[rows], o[rows], a[rows], r[rows], s2[rows], o2[rows], terminal[rows])

        metrics = run_episodes(env, episode_seeds, policy, store, tc.bootstrap_on_truncation)
        losses: list[dict[str, float]] = []
        if self.learner is not None and self.buffer is not None and len(self.buffer) >= tc.learning_starts:
            losses = [
                self.learner.update_from(self.buffer, update_rng) for _ in range(n * tc.updates_per_episode)
            ]
        critic_loss = float(np.mean([x["critic_loss"] for x in losses])) if losses else math.nan
        actor_loss = float(np.mean([x["actor_loss"] for x in losses])) if losses else math.nan
        updates = self.learner.updates if self.learner is not None else 0
        return [
            {
                "episode": int(e),
                **{k: float(metrics[k][b]) for k in EPISODE_METRICS},
                "epsilon": tc.epsilon(int(e), 0, self.steps),
                "critic_loss": critic_loss,
                "actor_loss": actor_loss,
                "updates": updates,
            }
            for b, e in enumerate(episodes)
        ]


def _truncate_csv(path: Path, rows: int) -> None:
    """Keep the header and the first ``rows`` data rows (episodes already in the checkpoint)."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[: 1 + rows]))


def train(
    project: ProjectConfig,
    spec: RunSpec,
    directory: str | Path,
    *,
    progress_position: int | None = None,
    stop_after_episodes: int | None = None,
    evaluate_after: bool = True,
) -> RunOutcome:
    """Train (or resume, or skip when finished) the run ``spec`` into ``directory``.

    Files: metrics.csv (one row per episode), init.pt (untrained networks), resume.pt (while
    running: networks, optimizers, replay buffer), final.pt (trained), eval_*.npz, summary.json.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    summary_path = directory / "summary.json"
    if summary_path.exists():
        return RunOutcome(directory, True, spec.episodes)
    torch.set_num_threads(project.training.torch_threads)
    run = _Run(project, spec, directory)
    csv_path, resume_path = directory / "metrics.csv", directory / "resume.pt"
    if not (directory / "init.pt").exists():
        save_checkpoint(directory / "init.pt", run.checkpoint(0, with_buffer=False))
    start = run.restore(load_checkpoint(resume_path)) if resume_path.exists() else 0
    if start == 0:
        csv_path.unlink(missing_ok=True)
    _truncate_csv(csv_path, start)
    tc = run.cfg.training
    bar = None
    if progress_position is not None:
        from tqdm import tqdm

        bar = tqdm(
            total=spec.episodes,
            initial=start,
            position=progress_position,
            leave=False,
            desc=f"{spec.name} s{spec.seed}",
            dynamic_ncols=True,
        )
    began = time.perf_counter()
    done = start
    with csv_path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS, lineterminator="\n")
        if start == 0:
            writer.writeheader()
        while done < spec.episodes:
            n = min(tc.parallel_episodes, spec.episodes - done)
            rows = run.train_chunk(done, n)
            writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in r.items()} for r in rows)
            fh.flush()
            before, done = done, done + n
            if bar is not None:
                bar.update(n)
            stop = stop_after_episodes is not None and done >= stop_after_episodes and done < spec.episodes
            if stop or (done // tc.checkpoint_every > before // tc.checkpoint_every and done < spec.episodes):
                save_checkpoint(resume_path, run.checkpoint(done, with_buffer=True))
            if stop:
                if bar is not None:
                    bar.close()
                return RunOutcome(directory, False, done)
    if bar is not None:
        bar.close()
    save_checkpoint(directory / "final.pt", run.checkpoint(done, with_buffer=False))
    train_s = time.perf_counter() - began
    if evaluate_after:
        evaluate_run(project, spec, directory, run)
    counts = parameter_counts(run.actors, run.learner.critic) if run.learner is not None else {}
    summary = {
        "name": spec.name,
        "algo": spec.algo,
        "noise": spec.noise,
        "seed": spec.seed,
        "episodes": spec.episodes,
        "parameters": counts,
        "train_wall_s_this_session": train_s,
        "architecture": []
        if run.learner is None
        else [run.learner.actor_architecture(0), run.learner.critic.architecture()],
    }
    summary_path.write_text(json.dumps(summary, indent=2))
    resume_path.unlink(missing_ok=True)
    return RunOutcome(directory, True, done)


def evaluate_run(project: ProjectConfig, spec: RunSpec, directory: Path, run: _Run) -> None:
    """Greedy evaluations of a finished run (docs/training.md "Inference").

    eval_noisy.npz: trained fleet in the experiment's inference noise (Table/Fig. inference);
    eval_trained.npz / eval_untrained.npz: trained / initial fleet in the training env (Fig. energy).
    """
    ex, tc = project.experiment, run.cfg.training
    seeds = [derive_seed(spec.seed, EVAL_EPISODE, i) for i in range(ex.inference_episodes)]
    batch = max(1, min(tc.parallel_episodes * 4, len(seeds)))
    noisy_env = with_noise(project.env, ex.inference_noise)
    evaluate(noisy_env, run.actors, seeds, derive_seed(spec.seed, EVAL_ACTION, 0), batch).save(
        str(directory / "eval_noisy.npz")
    )
    evaluate(run.cfg.env, run.actors, seeds, derive_seed(spec.seed, EVAL_ACTION, 1), batch).save(
        str(directory / "eval_trained.npz")
    )
    untrained = None
    if run.learner is not None:
        fresh = _Run(project, spec, directory)
        assert fresh.learner is not None
        fresh.learner.load_state_dict(load_checkpoint(directory / "init.pt"))
        untrained = fresh.actors
    evaluate(run.cfg.env, untrained, seeds, derive_seed(spec.seed, EVAL_ACTION, 1), batch).save(
        str(directory / "eval_untrained.npz")
    )
