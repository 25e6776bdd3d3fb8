"""Offline training runs (Algorithm 1 lines 1-19) with exact resume, then their evaluations.

Episodes are simulated ``training.parallel_episodes`` at a time (one batched env); after each such
chunk of n episodes the learner does ``n * training.updates_per_episode`` update rounds once D
holds ``training.learning_starts`` transitions. Every random draw comes from a stream derived from
(seed, chunk) so a run resumed from a checkpoint continues exactly as an uninterrupted one.

:func:`train_batch` trains R compatible runs (:func:`batch_key`) as one batch: their worlds are
stepped together (:class:`RunWorlds`), their actors decide in one stacked forward, their replay
buffers are one array with a run axis (:class:`RunReplay`), and one :class:`BatchedLearner` updates
them all. Each run keeps its own seed-derived streams, networks, optimizers, CSV and checkpoints, so a
run inside a batch is the same run as alone (to float rounding; docs/training.md "Batched runs").
:func:`train` is a batch of one.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from qmacn_ros.env import N_ACTIONS, with_noise
from qmacn_ros.env.episode_metrics import EPISODE_COLUMNS
from qmacn_ros.experiments.rollout import RunWorlds, evaluate, run_batch_episodes
from qmacn_ros.experiments.runs import (
    ACTION,
    EVAL_ACTION,
    EVAL_EPISODE,
    TRAIN_EPISODE,
    UPDATE,
    RunSpec,
    derive_seed,
)
from qmacn_ros.interface.profile import ProjectConfig, config_dict
from qmacn_ros.learning import (
    BatchedLearner,
    CTDELearner,
    NetworkSizes,
    RunReplay,
    build_networks,
    checkpoint_dict,
    load_checkpoint,
    parameter_counts,
    save_checkpoint,
    select_actions,
)
from qmacn_ros.learning.stacked import NetworkStack, network_stack
from qmacn_ros.schema import replace

CSV_COLUMNS = ("episode", *EPISODE_COLUMNS, "epsilon", "critic_loss", "actor_loss", "updates")


@dataclass(frozen=True)
class RunOutcome:
    directory: Path
    completed: bool  # False: stopped early by ``stop_after_episodes``
    episodes_done: int


def run_config(project: ProjectConfig, spec: RunSpec) -> ProjectConfig:
    """The profile of one run: training noise and the spec's overrides applied, ``reward_scale: auto``
    resolved against the quantum critic's range beta_c (for QMACN and CMARL alike)."""
    training = project.training.resolved(project.env, project.critic.beta)
    if spec.lr_actor is not None:
        training = replace(training, "training", lr_actor=spec.lr_actor)
    if spec.classical_hidden is not None:
        training = replace(training, "training", classical_hidden=spec.classical_hidden)
    if spec.critic_input is not None:
        training = replace(training, "training", critic_input=spec.critic_input)
    return ProjectConfig(
        env=with_noise(project.env, spec.noise, spec.regime),
        actor=project.actor,
        critic=project.critic,
        training=training,
        experiment=project.experiment,
    )


class _Run:
    """State of one run in progress (networks, learner; the buffer lives in the batch's RunReplay)."""

    def __init__(self, project: ProjectConfig, spec: RunSpec, directory: Path) -> None:
        self.cfg = run_config(project, spec)
        self.spec, self.dir = spec, directory
        tc = self.cfg.training
        env = self.cfg.env
        self.steps = env.steps_per_episode
        self.sizes = NetworkSizes(env.world.n_uavs, env.obs_dim, env.state_dim, N_ACTIONS)
        self.learner: CTDELearner | None = None
        if spec.algo != "random":
            actors, critic = build_networks(
                spec.algo, self.cfg.actor, self.cfg.critic, tc, self.sizes, spec.seed
            )
            self.learner = CTDELearner(actors, critic, tc)

    @property
    def actors(self) -> list | None:
        return None if self.learner is None else self.learner.actors

    def checkpoint(self, episodes_done: int, buffer: dict[str, Any] | None = None) -> dict[str, Any]:
        progress = {
            "episodes_done": episodes_done,
            "episodes": self.spec.episodes,
            "name": self.spec.name,
            "noise": self.spec.noise,
            "seed": self.spec.seed,
        }
        rng = {"scheme": "derive_seed(seed, tag, chunk first episode)", "torch": torch.get_rng_state()}
        body = checkpoint_dict(self.spec.algo, self.learner, config_dict(self.cfg), progress, rng)
        if buffer is not None:
            body["buffer"] = buffer
        return body

    def restore(self, data: dict[str, Any]) -> int:
        if data["algo"] != self.spec.algo or data["progress"].get("seed") != self.spec.seed:
            raise ValueError(f"{self.dir}: resume checkpoint belongs to another run")
        if self.learner is not None:
            self.learner.load_state_dict(data)
        torch.set_rng_state(data["rng"]["torch"])
        return int(data["progress"]["episodes_done"])


def batch_key(project: ProjectConfig, spec: RunSpec) -> tuple:
    """Runs with equal keys can train as one batch: same algorithm, network shapes, length and
    training config up to the actor learning rate (the training noise may differ)."""
    cfg = run_config(project, spec)
    tc = dataclasses.replace(cfg.training, lr_actor=project.training.lr_actor)
    env = {k: v for k, v in config_dict(cfg)["env"].items() if k != "noise"}
    return (spec.algo, spec.episodes, cfg.actor, cfg.critic, tc, json.dumps(env, sort_keys=True))


class RunBatch:
    """R runs trained side by side (module docstring)."""

    def __init__(self, project: ProjectConfig, specs: Sequence[RunSpec], directories: Sequence[Path]) -> None:
        keys = {batch_key(project, s) for s in specs}
        if len(keys) != 1:
            raise ValueError("runs of one batch must share algorithm, shapes, length and training config")
        self.runs = [_Run(project, spec, d) for spec, d in zip(specs, directories, strict=True)]
        first = self.runs[0]
        self.tc, self.sizes, self.steps = first.cfg.training, first.sizes, first.steps
        self.algo = first.spec.algo
        self.replay: RunReplay | None = None
        self.learner: BatchedLearner | None = None
        self.actor_stack = None
        if self.algo != "random":
            sz = self.sizes
            self.replay = RunReplay(len(self.runs), self.tc.buffer_capacity, sz.state_dim, sz.n_uavs,
                                    sz.obs_dim, [r.spec.seed for r in self.runs], sz.n_actions)
            self.learner = BatchedLearner([r.learner for r in self.runs])
            # every actor of every run, run-major (r * M + m), for the decentralized decisions
            self.actor_stack = network_stack([a for r in self.runs for a in r.actors])

    @staticmethod
    def probabilities(obs: np.ndarray, stack: NetworkStack) -> np.ndarray:
        """pi_theta_m(.|o_m) (R, n, M, A) of R runs' actors (``stack``: run-major, r * M + m); actor m
        of run r sees obs[r, :, m] only."""
        r, n, m, d = obs.shape
        x = torch.from_numpy(np.ascontiguousarray(obs.transpose(0, 2, 1, 3).reshape(r * m, n, d)))
        with torch.no_grad():
            probs = torch.softmax(stack(x), dim=-1).double().numpy()
        return probs.reshape(r, m, n, -1).transpose(0, 2, 1, 3)

    def train_chunk(self, first: int, n: int, members: Sequence[int] | None = None
                    ) -> list[list[dict[str, float]]]:
        """Episodes first .. first+n-1 of the runs ``members`` (default: all) side by side, then their
        update rounds; each member's CSV rows."""
        tc = self.tc
        members = list(range(len(self.runs))) if members is None else list(members)
        runs = [self.runs[i] for i in members]
        seeds = [r.spec.seed for r in runs]
        worlds = RunWorlds([r.cfg.env for r in runs], n)
        episode_seeds = np.array([[derive_seed(s, TRAIN_EPISODE, first + b) for b in range(n)]
                                  for s in seeds])
        action_rngs = [np.random.default_rng(derive_seed(s, ACTION, first)) for s in seeds]
        update_rngs = [np.random.default_rng(derive_seed(s, UPDATE, first)) for s in seeds]
        episodes = np.arange(first, first + n)
        m_count = self.sizes.n_uavs
        stack = None
        if self.actor_stack is not None:
            stack = self.actor_stack if len(members) == len(self.runs) else network_stack(
                [a for r in runs for a in r.actors])

        def policy(obs: np.ndarray, t: int) -> np.ndarray:
            eps = np.array([tc.epsilon(int(e), t, self.steps) for e in episodes])
            probs = None if stack is None else self.probabilities(obs, stack)
            return np.stack([
                select_actions(None if probs is None else probs[i], (n, m_count), eps, rng,
                               tc.action_selection, self.sizes.n_actions)
                for i, rng in enumerate(action_rngs)
            ])

        def store(now, actions, nxt, no_bootstrap, active) -> None:
            if self.replay is not None:
                self.replay.add(active, runs=members, state=now.state, observations=now.observations,
                                actions=actions, reward=nxt.reward, next_state=nxt.state,
                                next_observations=nxt.observations, terminal=no_bootstrap)

        metrics = run_batch_episodes(worlds, episode_seeds, policy, store, tc.bootstrap_on_truncation)
        losses = self._update(n * tc.updates_per_episode, update_rngs, members)
        rows = []
        for i, run in enumerate(runs):
            critic_loss = float(np.mean([x["critic_loss"] for x in losses[i]])) if losses[i] else math.nan
            actor_loss = float(np.mean([x["actor_loss"] for x in losses[i]])) if losses[i] else math.nan
            updates = run.learner.updates if run.learner is not None else 0
            rows.append([
                {
                    "episode": int(e),
                    **{k: float(metrics[k][i, b]) for k in EPISODE_COLUMNS},
                    "epsilon": tc.epsilon(int(e), 0, self.steps),
                    "critic_loss": critic_loss,
                    "actor_loss": actor_loss,
                    "updates": updates,
                }
                for b, e in enumerate(episodes)
            ])
        return rows

    def _update(self, rounds: int, rngs: list[np.random.Generator], members: list[int]
                ) -> list[list[dict[str, float]]]:
        """``rounds`` update rounds for every member whose buffer holds ``learning_starts`` transitions
        (``rngs[i]`` samples member i's mini-batches); each member's losses."""
        out: list[list[dict[str, float]]] = [[] for _ in members]
        if self.replay is None or self.learner is None:
            return out
        ready = [i for i, r in enumerate(members) if self.replay.size[r] >= self.tc.learning_starts]
        if not ready:
            return out
        runs = [members[i] for i in ready]
        learner = self.learner if len(runs) == len(self.runs) else BatchedLearner(
            [self.runs[r].learner for r in runs])
        for _ in range(rounds):
            batches = [self.replay.sample(self.tc.batch_size, [rngs[i] for i in ready], runs=runs)
                       for _ in range(learner.batches_per_update)]
            for i, loss in zip(ready, learner.update(batches), strict=True):
                out[i].append(loss)
        return out


def _truncate_csv(path: Path, rows: int) -> None:
    """Keep the header and the first ``rows`` data rows (episodes already in the checkpoint)."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[: 1 + rows]))


# Resume files of a run folder. A batch writes every run's RESUME_NEXT, then every run's COMMIT
# marker, then renames RESUME_NEXT over RESUME: a SIGKILL at any point leaves either every run at the
# old checkpoint (no marker anywhere: the RESUME_NEXT files are dropped) or every new checkpoint
# complete (a marker somewhere: the renames are finished on restart).
RESUME, RESUME_NEXT, COMMIT = "resume.pt", "resume.next.pt", "resume.commit"


def _recover_checkpoints(directories: Sequence[Path]) -> None:
    """Finish or roll back a batch checkpoint that a kill interrupted (see RESUME_NEXT)."""
    committed = any((d / COMMIT).exists() for d in directories)
    for d in directories:
        if (d / RESUME_NEXT).exists():
            if committed:
                os.replace(d / RESUME_NEXT, d / RESUME)
            else:
                (d / RESUME_NEXT).unlink()
        (d / COMMIT).unlink(missing_ok=True)


def _save_batch_checkpoint(batch: RunBatch, done: int) -> None:
    for i, run in enumerate(batch.runs):
        buffer = None if batch.replay is None else batch.replay.run_state_dict(i)
        save_checkpoint(run.dir / RESUME_NEXT, run.checkpoint(done, buffer))
    for run in batch.runs:
        (run.dir / COMMIT).write_text(f"{done}\n")
    _recover_checkpoints([r.dir for r in batch.runs])


def _progress_bar(specs: Sequence[RunSpec], initial: int, position: int | None):
    """One bar of run-episodes for the batch (``initial``: the run-episodes already done)."""
    if position is None:
        return None
    from tqdm import tqdm

    first = specs[0]
    desc = f"{first.name} s{first.seed}" if len(specs) == 1 else f"{len(specs)} {first.algo} runs"
    return tqdm(total=len(specs) * first.episodes, initial=initial, position=position,
                leave=False, desc=desc, unit="run-ep", dynamic_ncols=True)


def train(
    project: ProjectConfig,
    spec: RunSpec,
    directory: str | Path,
    *,
    progress_position: int | None = None,
    stop_after_episodes: int | None = None,
    evaluate_after: bool = True,
) -> RunOutcome:
    """Train (or resume, or skip when finished) the run ``spec`` into ``directory`` (a batch of one).

    Files: metrics.csv (one row per episode), init.pt (untrained networks), resume.pt (while
    running: networks, optimizers, replay buffer), final.pt (trained), eval_*.npz, summary.json.
    """
    return train_batch(project, [spec], [Path(directory)], progress_position=progress_position,
                       stop_after_episodes=stop_after_episodes, evaluate_after=evaluate_after)[0]


def train_batch(
    project: ProjectConfig,
    specs: Sequence[RunSpec],
    directories: Sequence[str | Path],
    *,
    progress_position: int | None = None,
    stop_after_episodes: int | None = None,
    evaluate_after: bool = True,
) -> list[RunOutcome]:
    """Train (or resume, or skip when finished) the compatible runs ``specs`` as one batch.

    Each run writes the files of :func:`train` into its own directory. Finished runs (summary.json)
    are skipped; the others resume from their last checkpoints (runs behind the others train alone
    until they catch up; a run's results do not depend on its batch).
    """
    dirs = [Path(d) for d in directories]
    for d in dirs:
        d.mkdir(parents=True, exist_ok=True)
    todo = [i for i, d in enumerate(dirs) if not (d / "summary.json").exists()]
    outcomes = {i: RunOutcome(dirs[i], True, specs[i].episodes) for i in range(len(specs)) if i not in todo}
    if not todo:
        return [outcomes[i] for i in range(len(specs))]
    torch.set_num_threads(project.training.torch_threads)
    specs_todo, dirs_todo = [specs[i] for i in todo], [dirs[i] for i in todo]
    _recover_checkpoints(dirs_todo)
    batch = RunBatch(project, specs_todo, dirs_todo)
    starts = []
    for i, run in enumerate(batch.runs):
        if not (run.dir / "init.pt").exists():
            save_checkpoint(run.dir / "init.pt", run.checkpoint(0))
        start = 0
        if (run.dir / RESUME).exists():
            data = load_checkpoint(run.dir / RESUME)
            start = run.restore(data)
            if batch.replay is not None:
                batch.replay.load_run_state_dict(i, data["buffer"])
        starts.append(start)
    done = list(starts)  # runs resumed at different episodes catch up first, without checkpoints
    episodes, tc = specs_todo[0].episodes, batch.tc
    handles = []
    for run, start in zip(batch.runs, starts, strict=True):
        csv_path = run.dir / "metrics.csv"
        if start == 0:
            csv_path.unlink(missing_ok=True)
        _truncate_csv(csv_path, start)
        fh = csv_path.open("a", newline="")
        writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS, lineterminator="\n")
        if start == 0:
            writer.writeheader()
        handles.append((fh, writer))
    bar = _progress_bar(specs_todo, sum(starts), progress_position)
    began = time.perf_counter()
    try:
        while min(done) < episodes:
            low = min(done)
            members = [i for i, d in enumerate(done) if d == low]
            ahead = [d for d in done if d > low]
            n = min(tc.parallel_episodes, episodes - low, *(d - low for d in ahead))
            rows = batch.train_chunk(low, n, members)
            for i, run_rows in zip(members, rows, strict=True):
                fh, writer = handles[i]
                writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in r.items()}
                                 for r in run_rows)
                fh.flush()
                done[i] = low + n
            if bar is not None:
                bar.update(n * len(members))
            if len(set(done)) > 1:
                continue
            now = done[0]
            stop = stop_after_episodes is not None and now >= stop_after_episodes and now < episodes
            if stop or (now // tc.checkpoint_every > low // tc.checkpoint_every and now < episodes):
                _save_batch_checkpoint(batch, now)
            if stop:
                for i in todo:
                    outcomes[i] = RunOutcome(dirs[i], False, now)
                return [outcomes[i] for i in range(len(specs))]
    finally:
        for fh, _w in handles:
            fh.close()
        if bar is not None:
            bar.close()
    train_s = time.perf_counter() - began
    for i, run in zip(todo, batch.runs, strict=True):
        _finish_run(project, run, episodes, train_s / len(batch.runs), len(batch.runs), evaluate_after)
        outcomes[i] = RunOutcome(run.dir, True, episodes)
    return [outcomes[i] for i in range(len(specs))]


def _finish_run(project: ProjectConfig, run: _Run, done: int, train_s: float, batch_runs: int,
                evaluate_after: bool) -> None:
    """final.pt, the evaluations and summary.json of a finished run; removes its resume checkpoint."""
    spec = run.spec
    save_checkpoint(run.dir / "final.pt", run.checkpoint(done))
    if evaluate_after:
        evaluate_run(project, spec, run.dir, run)
    counts = parameter_counts(run.actors, run.learner.critic) if run.learner is not None else {}
    summary = {
        "name": spec.name,
        "algo": spec.algo,
        "noise": spec.noise,
        "seed": spec.seed,
        "episodes": spec.episodes,
        "parameters": counts,
        "train_wall_s_this_session": train_s,
        "batch_runs": batch_runs,
        "architecture": []
        if run.learner is None
        else [run.learner.actor_architecture(0), run.learner.critic.architecture()],
    }
    (run.dir / "summary.json").write_text(json.dumps(summary, indent=2))
    (run.dir / RESUME).unlink(missing_ok=True)


def evaluate_run(project: ProjectConfig, spec: RunSpec, directory: Path, run: _Run) -> None:
    """Greedy evaluations of a finished run (docs/training.md "Inference"); existing files are kept.

    eval_noisy.npz: trained fleet in the experiment's inference noise (Table/Fig. inference);
    eval_noisy_strong.npz: the same in the strong noise regime (the robustness table's second regime);
    eval_trained.npz / eval_untrained.npz: trained / initial fleet in the training env (Fig. energy).
    """
    ex, tc = project.experiment, run.cfg.training
    seeds = [derive_seed(spec.seed, EVAL_EPISODE, i) for i in range(ex.inference_episodes)]
    batch = max(1, min(tc.parallel_episodes * 4, len(seeds)))
    jobs = [
        ("eval_noisy.npz", with_noise(project.env, ex.inference_noise), run.actors, 0),
        ("eval_noisy_strong.npz", with_noise(project.env, ex.inference_noise, "strong"), run.actors, 0),
        ("eval_trained.npz", run.cfg.env, run.actors, 1),
    ]
    untrained = None
    if run.learner is not None:
        fresh = _Run(project, spec, directory)
        assert fresh.learner is not None
        fresh.learner.load_state_dict(load_checkpoint(directory / "init.pt"))
        untrained = fresh.actors
    jobs.append(("eval_untrained.npz", run.cfg.env, untrained, 1))
    for name, env, actors, stream in jobs:
        if not (directory / name).exists():
            evaluate(env, actors, seeds, derive_seed(spec.seed, EVAL_ACTION, stream), batch).save(
                str(directory / name))


def complete_evaluations(project: ProjectConfig, spec: RunSpec, directory: Path) -> None:
    """Add the evaluations a finished run lacks (e.g. made before eval_noisy_strong existed)."""
    if not (directory / "summary.json").exists() or not (directory / "final.pt").exists():
        return
    run = _Run(project, spec, directory)
    if run.learner is not None:
        run.learner.load_state_dict(load_checkpoint(directory / "final.pt"))
    evaluate_run(project, spec, directory, run)
