"""Running batches of episodes: network inputs, per-episode metrics, greedy evaluation."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from torch import nn

from qmacn_ros.env import EnvConfig, MobileAccessEnv, StepOutput
from qmacn_ros.env.episode_metrics import EpisodeAccumulator, StepMetrics, current_names
from qmacn_ros.env.normalize import normalize_observations, normalize_state
from qmacn_ros.learning import act


def network_inputs(out: StepOutput, config: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """(observations (B, M, obs_dim), state (B, state_dim)) normalised float32, as the networks see them."""
    return normalize_observations(out.observations, config), normalize_state(out.state, config)


@dataclass(frozen=True)
class WorldStep:
    """One step of R runs x n episodes: network inputs with a run axis, and the step's metrics."""

    observations: np.ndarray  # (R, n, M, obs_dim) normalised float32
    state: np.ndarray         # (R, n, state_dim) normalised float32
    reward: np.ndarray        # (R, n)
    terminated: np.ndarray    # (R, n) bool: every battery empty (MobileAccessEnv's terminated)
    truncated: np.ndarray     # (R, n) bool: time limit reached
    metrics: StepMetrics      # flattened (R * n, ...), run-major


class RunWorlds:
    """The worlds of R runs, n episodes each, stepped as few batched environments as possible.

    Runs whose environments have the same configuration share one MobileAccessEnv (of batch
    runs x n); runs that differ (e.g. the training noise) are grouped by configuration. Every episode
    is a pure function of its episode seed, so grouping does not change any episode.
    """

    def __init__(self, configs: Sequence[EnvConfig], n: int) -> None:
        self.runs, self.n = len(configs), n
        groups: dict[EnvConfig, list[int]] = {}
        for r, cfg in enumerate(configs):
            groups.setdefault(cfg, []).append(r)
        self._groups = []
        for cfg, runs in groups.items():
            rows = (np.asarray(runs)[:, None] * n + np.arange(n)).reshape(-1)
            self._groups.append((cfg, np.asarray(runs), rows, MobileAccessEnv(cfg, batch_size=len(runs) * n)))
        env = self._groups[0][3]
        self.n_uavs, self.obs_dim, self.state_dim = env.n_uavs, env.obs_dim, env.state_dim
        self.steps_per_episode = env.steps_per_episode

    def _gather(self, outs: list[StepOutput]) -> WorldStep:
        r, n = self.runs, self.n
        if len(outs) == 1:
            out, cfg = outs[0], self._groups[0][0]
            obs, state = network_inputs(out, cfg)
            metrics = StepMetrics.of(out)
            shaped = (obs, state, out.reward, out.terminated, out.truncated)
        else:
            parts = [(network_inputs(out, g[0]), out) for out, g in zip(outs, self._groups, strict=True)]

            def merge(get) -> np.ndarray:
                first = get(parts[0])
                merged = np.empty((r * n, *first.shape[1:]), dtype=first.dtype)
                for part, g in zip(parts, self._groups, strict=True):
                    merged[g[2]] = get(part)
                return merged

            metrics = StepMetrics(*(merge(lambda p, f=f: getattr(StepMetrics.of(p[1]), f))
                                    for f in StepMetrics.__dataclass_fields__))
            shaped = (merge(lambda p: p[0][0]), merge(lambda p: p[0][1]), merge(lambda p: p[1].reward),
                      merge(lambda p: p[1].terminated), merge(lambda p: p[1].truncated))
        obs, state, reward, terminated, truncated = (a.reshape(r, n, *a.shape[1:]) for a in shaped)
        return WorldStep(obs, state, reward, terminated, truncated, metrics)

    def reset(self, episode_seeds: np.ndarray) -> WorldStep:
        """Start the episodes ``episode_seeds`` (R, n)."""
        seeds = np.asarray(episode_seeds, dtype=np.int64).reshape(self.runs, self.n)
        return self._gather([env.reset(episode_seeds=seeds[runs].reshape(-1))
                             for _c, runs, _rows, env in self._groups])

    def step(self, actions: np.ndarray) -> WorldStep:
        """Apply joint actions (R, n, M)."""
        return self._gather([env.step(actions[runs].reshape(-1, self.n_uavs))
                             for _c, runs, _rows, env in self._groups])


Transition = Callable[[WorldStep, np.ndarray, WorldStep, np.ndarray, np.ndarray], None]


def run_batch_episodes(
    worlds: RunWorlds,
    episode_seeds: np.ndarray,
    policy: Callable[[np.ndarray, int], np.ndarray],
    on_transition: Transition | None = None,
    bootstrap_on_truncation: bool = True,
    curves: dict[str, list] | None = None,
) -> dict[str, np.ndarray]:
    """Play the episodes ``episode_seeds`` (R, n) to the end; returns the episode metrics (R, n).

    ``policy(observations (R, n, M, obs_dim) normalised, t) -> actions (R, n, M)``.
    ``on_transition(before, actions, after, no_bootstrap, active)`` receives each step (arrays
    (R, n, ...)); rows whose episode already ended (every battery empty) are inactive.
    ``curves`` collects per-step means over all episodes when given.
    """
    now = worlds.reset(episode_seeds)
    r, n = worlds.runs, worlds.n
    acc = EpisodeAccumulator(r * n, worlds.n_uavs)
    active = np.ones((r, n), dtype=bool)
    for t in range(worlds.steps_per_episode):
        actions = policy(now.observations, t)
        nxt = worlds.step(actions)
        acc.add(nxt.metrics, active.reshape(-1))
        if on_transition is not None:
            no_bootstrap = nxt.terminated | (nxt.truncated & (not bootstrap_on_truncation))
            on_transition(now, actions, nxt, no_bootstrap, active)
        if curves is not None:
            m = nxt.metrics
            curves.setdefault("support_rate", []).append(float(m.support_rate.mean()))
            curves.setdefault("total_qos", []).append(float(m.total_qos.mean()))
            curves.setdefault("reward", []).append(float(m.reward.mean()))
            curves.setdefault("energy_total_j", []).append(float(m.energy_j.sum(axis=1).mean()))
        active = active & ~nxt.terminated
        now = nxt
        if bool(nxt.truncated.all()):
            break
    return {k: v.reshape(r, n) for k, v in acc.columns().items()}


def run_episodes(
    env_config: EnvConfig,
    episode_seeds: Sequence[int],
    policy: Callable[[np.ndarray, int], np.ndarray],
    curves: dict[str, list] | None = None,
) -> dict[str, np.ndarray]:
    """Play ``len(episode_seeds)`` episodes of one fleet side by side (metrics (B,)); ``policy(obs
    (B, M, obs_dim), t) -> (B, M)``. The one-run case of :func:`run_batch_episodes`."""
    worlds = RunWorlds([env_config], len(episode_seeds))
    metrics = run_batch_episodes(worlds, np.asarray(episode_seeds)[None],
                                 lambda obs, t: policy(obs[0], t)[None], curves=curves)
    return {k: v[0] for k, v in metrics.items()}


def greedy_policy(
    actors: Sequence[nn.Module] | None, rng: np.random.Generator
) -> Callable[[np.ndarray, int], np.ndarray]:
    """Inference policy: argmax of pi_theta_m(.|o_m) per UAV (epsilon 0); ``None`` = random walk."""
    return lambda obs, _t: act(actors, obs, 0.0, rng)


@dataclass(frozen=True)
class Evaluation:
    """Greedy evaluation over several episodes: per-step mean curves and per-episode metrics."""

    curves: dict[str, np.ndarray]
    episodes: dict[str, np.ndarray]

    def save(self, path: str) -> None:
        np.savez(
            path,
            **{f"curve_{k}": v for k, v in self.curves.items()},
            **{f"episode_{k}": v for k, v in self.episodes.items()},
        )

    @staticmethod
    def load(path: str) -> Evaluation:
        with np.load(path) as data:
            curves = {k[6:]: data[k] for k in data.files if k.startswith("curve_")}
            episodes = current_names({k[8:]: data[k] for k in data.files if k.startswith("episode_")})
        return Evaluation(curves, episodes)


def evaluate(
    config: EnvConfig,
    actors: Sequence[nn.Module] | None,
    episode_seeds: Sequence[int],
    action_seed: int,
    batch: int,
) -> Evaluation:
    """Run the greedy fleet for every seed of ``episode_seeds``, ``batch`` episodes side by side."""
    rng = np.random.default_rng(action_seed)
    per_episode: dict[str, list[np.ndarray]] = {}
    curve_sums: dict[str, np.ndarray] = {}
    seeds = list(episode_seeds)
    for first in range(0, len(seeds), batch):
        chunk = seeds[first : first + batch]
        curves: dict[str, list] = {}
        metrics = run_episodes(config, chunk, greedy_policy(actors, rng), curves=curves)
        for k, v in metrics.items():
            per_episode.setdefault(k, []).append(v)
        for k, v in curves.items():
            arr = np.asarray(v) * len(chunk)
            curve_sums[k] = curve_sums.get(k, np.zeros_like(arr)) + arr
    return Evaluation(
        {k: v / len(seeds) for k, v in curve_sums.items()},
        {k: np.concatenate(v) for k, v in per_episode.items()},
    )
