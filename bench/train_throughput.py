"""Training throughput of QMACN and CMARL at the paper's sizes (M=4, N=25, |B|=32).

Measures, per algorithm, side by side in one run:
  rollout  environment steps/s (batched env of B episodes + decentralized actor forward passes),
  update   update rounds/s (Algorithm 1 lines 13-17, per_agent scheme: M critic + M actor steps),
and the projected wall time of a paper-scale run (10k episodes, T steps, 1 round per episode),
split into its rollout and update parts. Prints a table and writes bench/results/train_throughput.json.

    python bench/train_throughput.py [--config config/default.yaml] [--seconds 3]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from qmacn_ros.config import load_config
from qmacn_ros.env import MobileAccessEnv
from qmacn_ros.experiments.rollout import network_inputs
from qmacn_ros.learning import CTDELearner, NetworkSizes, ReplayBuffer, act, build_networks


def timed(fn, seconds: float) -> tuple[float, int]:
    """Call ``fn`` repeatedly for about ``seconds``; returns (seconds per call, calls)."""
    fn()  # warm-up
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or n < 3:
        fn()
        n += 1
    return (time.perf_counter() - start) / n, n


def measure(algo: str, project, seconds: float, episodes: int) -> dict:
    """Rollout, environment and update rates of ``algo`` and the projected paper-scale run time."""
    tc = project.training
    B = tc.parallel_episodes
    env = MobileAccessEnv(project.env, batch_size=B)
    sizes = NetworkSizes(env.n_uavs, env.obs_dim, env.state_dim, env.n_actions)
    actors, critic = build_networks(algo, project.actor, project.critic, tc, sizes, seed=0)
    learner = CTDELearner(actors, critic, tc)
    rng = np.random.default_rng(0)
    out = env.reset(seed=0)
    state = {"out": out, "t": 0}

    def env_only():
        if state["t"] >= env.steps_per_episode:
            state["out"], state["t"] = env.reset(), 0
        state["out"] = env.step(rng.integers(0, 5, (B, env.n_uavs)))
        state["t"] += 1

    def rollout_step():
        if state["t"] >= env.steps_per_episode:
            state["out"], state["t"] = env.reset(), 0
        obs, _ = network_inputs(state["out"], project.env)
        state["out"] = env.step(act(actors, obs, 0.1, rng))
        state["t"] += 1

    buf = ReplayBuffer(tc.buffer_capacity, sizes.state_dim, sizes.n_uavs, sizes.obs_dim, seed=0)
    n = 2048
    buf.add(
        rng.random((n, sizes.state_dim)),
        rng.random((n, sizes.n_uavs, sizes.obs_dim)),
        rng.integers(0, 5, (n, sizes.n_uavs)),
        rng.random(n),
        rng.random((n, sizes.state_dim)),
        rng.random((n, sizes.n_uavs, sizes.obs_dim)),
        np.zeros(n, bool),
    )
    t_env, _ = timed(env_only, seconds)
    t_roll, _ = timed(rollout_step, seconds)
    t_upd, _ = timed(lambda: learner.update_from(buf, rng), seconds)
    steps = env.steps_per_episode
    rollout_s = episodes * steps / B * t_roll
    update_s = episodes * tc.updates_per_episode * t_upd
    return {
        "algo": algo,
        "parallel_episodes": B,
        "steps_per_episode": steps,
        "actor_params": actors[0].num_parameters(),
        "critic_params": critic.num_parameters(),
        "env_only_steps_per_s": B / t_env,
        "rollout_steps_per_s": B / t_roll,
        "update_rounds_per_s": 1.0 / t_upd,
        "update_scheme": tc.update_scheme,
        "projected_rollout_s": rollout_s,
        "projected_update_s": update_s,
        "projected_run_s": rollout_s + update_s,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default="config/default.yaml")
    ap.add_argument("--seconds", type=float, default=3.0, help="time budget per measurement")
    ap.add_argument("--episodes", type=int, default=10_000)
    ap.add_argument("--out", default="bench/results/train_throughput.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    project = load_config(args.config)
    tc = project.training
    B = tc.parallel_episodes
    rows = [measure(algo, project, args.seconds, args.episodes) for algo in ("qmacn", "cmarl")]
    base = rows[1]
    print(
        f"{'algo':6} {'params a/c':>11} {'env st/s':>9} {'rollout st/s':>12} {'upd/s':>7} "
        f"{'run: rollout':>13} {'+ updates':>10} {'= total':>9} {'x CMARL':>8}"
    )
    for r in rows:
        print(
            f"{r['algo']:6} {r['actor_params']:>5}/{r['critic_params']:<5} {r['env_only_steps_per_s']:9.0f} "
            f"{r['rollout_steps_per_s']:12.0f} {r['update_rounds_per_s']:7.1f} "
            f"{r['projected_rollout_s'] / 60:11.1f}mn {r['projected_update_s'] / 60:8.1f}mn "
            f"{r['projected_run_s'] / 60:7.1f}mn {r['projected_run_s'] / base['projected_run_s']:8.2f}"
        )
    print(f"(projection: {args.episodes} episodes, B={B} episodes side by side, one process, 1 torch thread)")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(
        json.dumps({"config": args.config, "episodes": args.episodes, "rows": rows}, indent=2)
    )


if __name__ == "__main__":
    main()
