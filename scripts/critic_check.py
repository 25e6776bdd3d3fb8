#!/usr/bin/env python3
"""Can the critics represent V? Held-out R^2 against Monte-Carlo returns on a fixed policy's rollouts.

Issue 14 item 1. The critics are the networks of ``qmacn_ros.learning.build_networks`` for the profile
(QMACN: the quantum critic, beta_c * <Z0>; CMARL: the MLP critic at its configured / matched width).
The targets are scaled returns c * G_t, c = ``--reward-scale`` ("auto": beta_c (1 - gamma) / r_max of
``qmacn_ros.env.bounds``, so that the largest possible return maps onto beta_c; the learner's
``training.reward_scale: auto`` is the same number).

Data. A fixed policy flies episodes of twice the profile's length (and twice the battery, so that no
UAV runs dry in the extension) from the map centre; the states of the first T steps (T = the profile's
steps per episode) get G_t = sum_k gamma^k r_{t+k} over the rest of the long episode, so the truncation
weighs at most gamma^T (2.6 % at gamma 0.98, T = 180): these are (nearly) the returns of the
bootstrapped, untruncated process that the learner's V estimates. Policies:
``tiling`` (default): each UAV flies to its cell of the best user-blind tiling by station keeping on its
GPS position, a uniformly random action with probability ``--epsilon`` (default ``training.epsilon_min``,
0.01: the exploration of all but the first ~29 episodes of a training run); ``walk``: uniform random
actions. The returns' predictability from the state falls with epsilon (more random future).
Episodes are split by episode into train and held-out.

Fits (each from the same initialisation, Adam with the learning rate ``--lr`` decayed to lr/100 on a
cosine over the steps, mini-batches of ``--batch`` states):
  mc  regression of V(s_t) on c G_t (MSE), ``--steps`` steps
  td  TD(0): target c r_t + gamma V(s_{t+1}) held constant (no target network), ``--steps`` steps
R^2 = 1 - MSE / Var on the held-out states (scale-free). Also: a ridge regression of c G_t on the state
(a linear reference), the share of targets outside +-beta_c. Writes ``docs/results/critic_check.json``.

    python scripts/critic_check.py [--config config/default.yaml] [--reward-scale auto|C]
        [--policy tiling|walk] [--episodes 400] [--held-out 100] [--steps 4000] [--seed 0] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import torch

from qmacn_ros.env import MobileAccessEnv
from qmacn_ros.env.bounds import return_upper_bound, reward_scale_for, reward_upper_bound
from qmacn_ros.env.normalize import normalize_state
from qmacn_ros.env.placement import best_tiling, station_keeping_actions
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning.algorithms import NetworkSizes, build_networks
from qmacn_ros.schema import replace

ROOT = Path(__file__).resolve().parents[1]
GOAL_R2 = 0.5


def collect(env_cfg, gamma: float, policy: str, epsilon: float, episodes: int, seed: int) -> dict:
    """Raw states (E, T, D) of the first T steps, their returns G (E, T) over the doubled episode, and the
    rewards (E, T) and next states (E, T, D) for TD."""
    steps = env_cfg.steps_per_episode
    # twice the episode and twice the battery: no UAV runs dry in the extension, so the returns continue
    # the dynamics of the first T steps (what a value bootstrapped through the time limit assumes; the
    # state shows no energy, so deaths after T would be noise the critic cannot predict)
    long_cfg = replace(env_cfg, "env", world=replace(env_cfg.world, "env.world",
                                                      episode_s=2.0 * env_cfg.world.episode_s),
                       uav=replace(env_cfg.uav, "env.uav", battery_mah=2.0 * env_cfg.uav.battery_mah))
    env = MobileAccessEnv(long_cfg, batch_size=episodes, seed=seed)
    rng = np.random.default_rng(seed)
    targets = best_tiling(env_cfg)["uav_xy"]
    move_m = env_cfg.uav.speed_mps * env_cfg.world.step_s
    out = env.reset()
    states, rewards = [out.state.astype(np.float32)], []
    while not out.truncated[0]:
        random_a = rng.integers(0, env.n_actions, size=(episodes, env.n_uavs))
        if policy == "walk":
            actions = random_a
        else:
            gps = out.observations[..., :2]
            keep = station_keeping_actions(gps, np.broadcast_to(targets, gps.shape), move_m)
            actions = np.where(rng.random((episodes, env.n_uavs)) < epsilon, random_a, keep)
        out = env.step(actions)
        states.append(out.state.astype(np.float32))
        rewards.append(out.reward)
    s = np.stack(states, axis=1)                                 # (E, 2T + 1, D), raw
    r = np.stack(rewards, axis=1)                                # (E, 2T)
    g = np.zeros_like(r)
    acc = np.zeros(episodes)
    for t in range(r.shape[1] - 1, -1, -1):
        acc = r[:, t] + gamma * acc
        g[:, t] = acc
    return {"states": s[:, :steps], "next_states": s[:, 1:steps + 1],
            "rewards": r[:, :steps].astype(np.float32), "returns": g[:, :steps].astype(np.float32)}


def normalized(data: dict, env_cfg, order: str) -> dict:
    """``data`` with the states through ``normalize_state`` for ``env.normalize.state_order = order``."""
    cfg = replace(env_cfg, "env", normalize=replace(env_cfg.normalize, "env.normalize", state_order=order))
    return {**data, "states": normalize_state(data["states"], cfg),
            "next_states": normalize_state(data["next_states"], cfg)}


def r2(pred: np.ndarray, target: np.ndarray) -> float:
    return float(1.0 - np.mean((pred - target) ** 2) / np.var(target))


def fit(critic: torch.nn.Module, data: dict, train: np.ndarray, scale: float, gamma: float, mode: str,
        steps: int, lr: float, batch: int, seed: int) -> list[float]:
    gen = np.random.default_rng(seed)
    s = torch.from_numpy(data["states"][train])
    s_next = torch.from_numpy(data["next_states"][train])
    r = torch.from_numpy(data["rewards"][train]) * scale
    g = torch.from_numpy(data["returns"][train]) * scale
    e, t = r.shape
    opt = torch.optim.Adam(critic.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps, eta_min=lr / 100.0)
    losses = []
    for _ in range(steps):
        ei, ti = gen.integers(0, e, batch), gen.integers(0, t, batch)
        v = critic(s[ei, ti]).reshape(-1)
        if mode == "mc":
            target = g[ei, ti]
        else:
            with torch.no_grad():
                target = r[ei, ti] + gamma * critic(s_next[ei, ti]).reshape(-1)
        loss = torch.mean((v - target) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
    return losses


def predict(critic: torch.nn.Module, states: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        flat = torch.from_numpy(states.reshape(-1, states.shape[-1]))
        return critic(flat).reshape(states.shape[:-1]).numpy()


def ridge_r2(data: dict, train: np.ndarray, test: np.ndarray, scale: float, alpha: float = 1.0) -> float:
    x = data["states"][train].reshape(-1, data["states"].shape[-1]).astype(float)
    y = data["returns"][train].reshape(-1) * scale
    mu_x, mu_y = x.mean(0), y.mean()
    xc = x - mu_x
    w = np.linalg.solve(xc.T @ xc + alpha * np.eye(x.shape[1]), xc.T @ (y - mu_y))
    xt = data["states"][test].reshape(-1, x.shape[1])
    return r2((xt - mu_x) @ w + mu_y, data["returns"][test].reshape(-1) * scale)


def check(project, sizes: NetworkSizes, data: dict, train: np.ndarray, test: np.ndarray, scale: float,
          mode: str, algo: str, a: argparse.Namespace) -> dict:
    """Fit the critic of ``algo`` (fresh from build_networks) and score it on the held-out episodes."""
    _, critic = build_networks(algo, project.actor, project.critic, project.training, sizes, a.seed)
    t0 = time.time()
    losses = fit(critic, data, train, scale, project.training.gamma, mode, a.steps, a.lr, a.batch, a.seed)
    g = data["returns"] * scale
    v_test, v_train = predict(critic, data["states"][test]), predict(critic, data["states"][train])
    held = r2(v_test, g[test])
    return {"parameters": int(sum(x.numel() for x in critic.parameters())), "r2_held_out": held,
            "r2_train": r2(v_train, g[train]), "v_mean_held_out": float(v_test.mean()),
            "target_mean_held_out": float(g[test].mean()), "final_loss": float(np.mean(losses[-100:])),
            "seconds": round(time.time() - t0, 1), "passes": bool(held >= GOAL_R2)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(ROOT / "config" / "default.yaml"))
    p.add_argument("--reward-scale", default="auto", help="'auto' (beta_c (1 - gamma) / r_max) or a number")
    p.add_argument("--policy", choices=["tiling", "walk"], default="tiling")
    p.add_argument("--epsilon", type=float, default=None,
                   help="random-action probability of the tiling policy (default: training.epsilon_min)")
    p.add_argument("--episodes", type=int, default=400)
    p.add_argument("--held-out", type=int, default=100)
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--lr", type=float, default=0.01)
    p.add_argument("--modes", nargs="+", choices=["mc", "td"], default=["mc", "td"])
    p.add_argument("--algos", nargs="+", choices=["qmacn", "cmarl"], default=["qmacn", "cmarl"])
    p.add_argument("--state-orders", nargs="+", choices=["user", "canonical"], default=["user", "canonical"],
                   help="env.normalize.state_order of the critic's input (docs/environment.md)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(ROOT / "docs" / "results" / "critic_check.json"))
    a = p.parse_args(argv)
    if not 1 <= a.held_out < a.episodes:
        p.error("--held-out must be in [1, --episodes)")
    torch.set_num_threads(1)
    start = time.time()
    project = load_config(a.config)
    env_cfg, training = project.env, project.training
    gamma, beta_c = training.gamma, project.critic.beta
    scale = reward_scale_for(env_cfg, gamma, beta_c) if a.reward_scale == "auto" else float(a.reward_scale)
    if a.epsilon is None:
        a.epsilon = training.epsilon_min
    raw = collect(env_cfg, gamma, a.policy, a.epsilon, a.episodes, a.seed)
    train, test = np.arange(a.episodes - a.held_out), np.arange(a.episodes - a.held_out, a.episodes)
    g = raw["returns"] * scale
    print(f"{a.policy} policy: {a.episodes} episodes x {g.shape[1]} states; scale {scale:.4g}; "
          "scaled returns "
          f"mean {g.mean():.3f} std {g.std():.3f} min {g.min():.3f} max {g.max():.3f} (beta_c {beta_c:g})")
    sizes = NetworkSizes(n_uavs=env_cfg.world.n_uavs, obs_dim=env_cfg.obs_dim,
                         state_dim=raw["states"].shape[-1])
    rows, ridge = [], {}
    for order in a.state_orders:
        data = normalized(raw, env_cfg, order)
        ridge[order] = ridge_r2(data, train, test, scale)
        for algo in a.algos:
            for mode in a.modes:
                row = {"state_order": order, "algo": algo, "mode": mode,
                       **check(project, sizes, data, train, test, scale, mode, algo, a)}
                rows.append(row)
                print(json.dumps(row), flush=True)
    result = {
        "script": "scripts/critic_check.py", "config": str(Path(a.config).resolve().relative_to(ROOT)),
        "policy": a.policy, "epsilon": a.epsilon, "episodes": a.episodes, "held_out": a.held_out,
        "states_per_episode": int(g.shape[1]), "steps": a.steps, "batch": a.batch, "lr": a.lr, "seed": a.seed,
        "gamma": gamma, "beta_c": beta_c, "reward_scale": scale, "reward_scale_arg": a.reward_scale,
        "reward_upper_bound": reward_upper_bound(env_cfg),
        "return_upper_bound": return_upper_bound(env_cfg, gamma),
        "scaled_returns": {"mean": float(g.mean()), "std": float(g.std()), "min": float(g.min()),
                           "max": float(g.max()), "share_outside_beta_c": float(np.mean(np.abs(g) > beta_c))},
        "ridge_r2_held_out": ridge, "goal_r2": GOAL_R2, "rows": rows,
        "seconds": round(time.time() - start, 1),
    }
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"ridge (linear) held-out R^2 {ridge}; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
