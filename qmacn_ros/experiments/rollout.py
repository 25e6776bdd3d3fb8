"""Running batches of episodes: network inputs, per-episode metrics, greedy evaluation."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from torch import nn

from qmacn_ros.env import EnvConfig, MobileAccessEnv, StepOutput
from qmacn_ros.env.normalize import normalize_observations, normalize_state
from qmacn_ros.learning import act

# Per-episode metrics of the training CSV (docs/training.md "Metrics").
EPISODE_METRICS = (
    "total_reward",
    "support_rate",
    "total_qos",
    "overlap",
    "energy_used_j",
    "energy_avg_j",
    "energy_final_j",
)


def network_inputs(out: StepOutput, config: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """(observations (B, M, obs_dim), state (B, state_dim)) normalised float32, as the networks see them."""
    return normalize_observations(out.observations, config), normalize_state(out.state, config)


@dataclass
class EpisodeAccumulator:
    """Sums the per-step metrics of B episodes into the per-episode metrics (EPISODE_METRICS)."""

    batch: int
    sums: dict[str, np.ndarray] = field(init=False)
    steps: np.ndarray = field(init=False)
    energy_final_j: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.sums = {k: np.zeros(self.batch) for k in EPISODE_METRICS[:-1]}
        self.steps = np.zeros(self.batch)
        self.energy_final_j = np.zeros(self.batch)

    def add(self, out: StepOutput, active: np.ndarray) -> None:
        w = active.astype(float)
        info = out.info
        self.sums["total_reward"] += w * out.reward
        self.sums["support_rate"] += w * info.support_rate
        self.sums["total_qos"] += w * info.total_qos
        self.sums["overlap"] += w * info.overlap
        self.sums["energy_used_j"] += w * info.energy_used_j.sum(axis=1)
        self.sums["energy_avg_j"] += w * info.energy_j.mean(axis=1)
        self.steps += w
        self.energy_final_j = np.where(active, info.energy_j.mean(axis=1), self.energy_final_j)

    def result(self) -> dict[str, np.ndarray]:
        """total_reward and energy_used_j are sums over the episode; the others per-step means."""
        n = np.maximum(self.steps, 1.0)
        return {
            "total_reward": self.sums["total_reward"],
            "support_rate": self.sums["support_rate"] / n,
            "total_qos": self.sums["total_qos"] / n,
            "overlap": self.sums["overlap"] / n,
            "energy_used_j": self.sums["energy_used_j"],
            "energy_avg_j": self.sums["energy_avg_j"] / n,
            "energy_final_j": self.energy_final_j,
        }


Transition = Callable[
    [np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None
]


def run_episodes(
    env: MobileAccessEnv,
    episode_seeds: Sequence[int],
    policy: Callable[[np.ndarray, int], np.ndarray],
    on_transition: Transition | None = None,
    bootstrap_on_truncation: bool = True,
    curves: dict[str, list] | None = None,
) -> dict[str, np.ndarray]:
    """Play ``len(episode_seeds)`` (= env.batch_size) episodes to the end; returns the episode metrics.

    ``policy(observations_normalised, t) -> actions (B, M)``. ``on_transition(s, o, a, r, s2, o2,
    terminal, active)`` receives each step's normalised transition; rows whose episode already ended
    (every battery empty) are inactive. ``curves`` collects per-step batch means when given.
    """
    cfg = env.config
    out = env.reset(episode_seeds=np.asarray(episode_seeds, dtype=np.int64))
    obs, state = network_inputs(out, cfg)
    acc = EpisodeAccumulator(env.batch_size)
    active = np.ones(env.batch_size, dtype=bool)
    for t in range(env.steps_per_episode):
        actions = policy(obs, t)
        out = env.step(actions)
        next_obs, next_state = network_inputs(out, cfg)
        acc.add(out, active)
        if on_transition is not None:
            no_bootstrap = out.terminal | (out.done & (not bootstrap_on_truncation))
            on_transition(state, obs, actions, out.reward, next_state, next_obs, no_bootstrap, active)
        if curves is not None:
            curves.setdefault("support_rate", []).append(float(out.info.support_rate.mean()))
            curves.setdefault("total_qos", []).append(float(out.info.total_qos.mean()))
            curves.setdefault("reward", []).append(float(out.reward.mean()))
            curves.setdefault("energy_total_j", []).append(float(out.info.energy_j.sum(axis=1).mean()))
        active = active & ~out.terminal
        obs, state = next_obs, next_state
        if bool(out.done.all()):
            break
    return acc.result()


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
            episodes = {k[8:]: data[k] for k in data.files if k.startswith("episode_")}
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
        env = MobileAccessEnv(config, batch_size=len(chunk))
        curves: dict[str, list] = {}
        metrics = run_episodes(env, chunk, greedy_policy(actors, rng), curves=curves)
        for k, v in metrics.items():
            per_episode.setdefault(k, []).append(v)
        for k, v in curves.items():
            arr = np.asarray(v) * len(chunk)
            curve_sums[k] = curve_sums.get(k, np.zeros_like(arr)) + arr
    return Evaluation(
        {k: v / len(seeds) for k, v in curve_sums.items()},
        {k: np.concatenate(v) for k, v in per_episode.items()},
    )
