#!/usr/bin/env python3
"""Can the critics represent V? Two studies of the critic's fit, one script (issue 24 item 5 merged them).

    python scripts/critic_check.py check [...]      # held-out R^2 on a fixed policy's returns (issue 14)
    python scripts/critic_check.py diagnose [...]   # candidate quantum-critic configurations

``check``:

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

    python scripts/critic_check.py check [--config config/default.yaml] [--reward-scale auto|C]
        [--policy tiling|walk] [--episodes 400] [--held-out 100] [--steps 4000] [--seed 0] [--out FILE]

``diagnose``:

Collects global states of random-walk episodes of the profile's env (uniform random actions,
``normalize_state``) with their Monte-Carlo discounted returns G_t = sum_k gamma^k r_{t+k}
(gamma from the ``training`` section, truncated at the episode end), splits them by episode into
train / held-out, and fits several critic configurations:

  mc   regress V(s_t) on G_t (MSE, Adam, mini-batches), ``--steps`` steps
  td   TD(0) as in training: target r_t + gamma V(s_{t+1}) (held constant, no target network;
       truncation bootstrapped), ``--steps`` steps; scored against G_t like ``mc``

Columns: parameters, seconds of one forward+backward at B=32 (process CPU time, one thread),
R^2 on train and held-out states, V's mean, the standard deviation of V(s_{t+1}) - V(s_t) along the
held-out episodes ("jump"; the returns' own jump is printed as reference), and the std of <Z0>
over states at initialisation (output concentration).

Configurations are the profile's critic section with overrides ("old": input_scale pi, the
section of experiments 1-2; "profile": unchanged); ``readout=zmean`` measures the mean of
<Z_i> over all qubits (computed here from the engine's per-qubit expectations; the QuantumCritic
itself reads Z0 only), ``bias`` adds a trainable output offset (the engine has none). The matched
classical MLP critic of CMARL is the reference. Prints a table, writes bench/results/critic_fit.json.

    python scripts/critic_check.py diagnose [--config config/default.yaml] [--episodes 12] [--steps 400]
        [--only NAME ...] [--modes mc td]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import torch
from torch import nn

from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.env.bounds import return_upper_bound, reward_scale_for, reward_upper_bound
from qmacn_ros.env.normalize import normalize_state
from qmacn_ros.env.placement import best_tiling, station_keeping_actions
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning.algorithms import NetworkSizes, build_networks
from qmacn_ros.learning.classical import ClassicalCritic, matched_hidden
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.quantum import QNNConfig
from qmacn_ros.quantum.networks import QuantumNetwork
from qmacn_ros.schema import load_section, replace

ROOT = Path(__file__).resolve().parents[1]


def r2(pred: np.ndarray, target: np.ndarray) -> float:
    """Coefficient of determination 1 - MSE / Var(target) (scale-free)."""
    return float(1.0 - np.mean((pred - target) ** 2) / np.var(target))


def discounted_returns(r: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = sum_k gamma^k r_{t+k} over the rest of each episode (rows of ``r`` (E, T))."""
    g = np.zeros_like(r)
    acc = np.zeros(r.shape[0], dtype=r.dtype)
    for t in range(r.shape[1] - 1, -1, -1):
        acc = r[:, t] + gamma * acc
        g[:, t] = acc
    return g


# ---------------------------------------------------------------------- check (issue 14 item 1)
GOAL_R2 = 0.5


def collect_returns(env_cfg, gamma: float, policy: str, epsilon: float, episodes: int, seed: int) -> dict:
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
    g = discounted_returns(r, gamma)
    return {"states": s[:, :steps], "next_states": s[:, 1:steps + 1],
            "rewards": r[:, :steps].astype(np.float32), "returns": g[:, :steps].astype(np.float32)}


def normalized(data: dict, env_cfg, order: str) -> dict:
    """``data`` with the states through ``normalize_state`` for ``env.normalize.state_order = order``."""
    cfg = replace(env_cfg, "env", normalize=replace(env_cfg.normalize, "env.normalize", state_order=order))
    return {**data, "states": normalize_state(data["states"], cfg),
            "next_states": normalize_state(data["next_states"], cfg)}


def fit_scaled(critic: torch.nn.Module, data: dict, train: np.ndarray, scale: float, gamma: float, mode: str,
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
    losses = fit_scaled(critic, data, train, scale, project.training.gamma, mode, a.steps, a.lr, a.batch,
                        a.seed)
    g = data["returns"] * scale
    v_test, v_train = predict(critic, data["states"][test]), predict(critic, data["states"][train])
    held = r2(v_test, g[test])
    return {"parameters": int(sum(x.numel() for x in critic.parameters())), "r2_held_out": held,
            "r2_train": r2(v_train, g[train]), "v_mean_held_out": float(v_test.mean()),
            "target_mean_held_out": float(g[test].mean()), "final_loss": float(np.mean(losses[-100:])),
            "seconds": round(time.time() - t0, 1), "passes": bool(held >= GOAL_R2)}


def main_check(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="critic_check.py check", description=CHECK_DOC)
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
    raw = collect_returns(env_cfg, gamma, a.policy, a.epsilon, a.episodes, a.seed)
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
        "script": "scripts/critic_check.py check", "config": str(Path(a.config).resolve().relative_to(ROOT)),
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


# ------------------------------------------------------------ diagnose (the critic encoding study)
#: The critic section of experiments 1-2 (docs/results.md) differed from today's profiles only here.
OLD = {"input_scale": math.pi}
#: name -> (critic-section overrides, readout, trainable bias, Adam lr); "profile" is the section as is
CANDIDATES: dict[str, tuple[dict, str, bool, float]] = {
    "old": (OLD, "z0", False, 0.01),
    "profile": ({}, "z0", False, 0.01),
    "beta30": ({**OLD, "beta": 30.0}, "z0", False, 0.01),
    "scale0.5": ({"input_scale": 0.5}, "z0", False, 0.01),
    "scale0.1": ({"input_scale": 0.1}, "z0", False, 0.01),
    "scale0.1_b20": ({"input_scale": 0.1, "beta": 20.0}, "z0", False, 0.01),
    "scale0.05": ({"input_scale": 0.05}, "z0", False, 0.01),
    "init0.1": ({**OLD, "init_scale": 0.1}, "z0", False, 0.01),
    "s0.1_i0.1": ({"input_scale": 0.1, "init_scale": 0.1}, "z0", False, 0.01),
    "s0.3_i0.1": ({"input_scale": 0.3, "init_scale": 0.1}, "z0", False, 0.01),
    "s0.3_i0.1_b20": ({"input_scale": 0.3, "init_scale": 0.1, "beta": 20.0}, "z0", False, 0.01),
    "ry_s0.3_i0.1": ({"encoding": "ry", "input_scale": 0.3, "init_scale": 0.1}, "z0", False, 0.01),
    "q8_s0.3_i0.1": ({"qubits": 8, "input_scale": 0.3, "init_scale": 0.1}, "z0", False, 0.01),
    "zmean": (OLD, "zmean", False, 0.01),
    "bias": (OLD, "z0", True, 0.01),
    "s0.3_i0.1_bias": ({"input_scale": 0.3, "init_scale": 0.1}, "z0", True, 0.01),
}


class ScratchCritic(nn.Module):
    """beta * readout(<Z_i>) (+ bias) of a QuantumNetwork: the QuantumCritic, plus diagnostic options."""

    def __init__(self, config: QNNConfig, input_dim: int, readout: str, bias: bool) -> None:
        super().__init__()
        n_out = config.qubits if readout == "zmean" else 1
        self.net = QuantumNetwork(config, input_dim, n_out)
        self.beta = config.beta
        self.bias = nn.Parameter(torch.zeros(())) if bias else None

    def z(self, x: torch.Tensor) -> torch.Tensor:
        return self.net.expectations(x).mean(dim=-1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        v = self.beta * self.z(x)
        return v + self.bias if self.bias is not None else v


def collect_walk(env_cfg, gamma: float, episodes: int, seed: int) -> dict[str, np.ndarray]:
    """States (E, T+1, D), rewards (E, T), MC returns (E, T) of random-walk episodes."""
    env = MobileAccessEnv(env_cfg, batch_size=episodes, seed=seed)
    rng = np.random.default_rng(seed)
    out = env.reset()
    states, rewards = [normalize_state(out.state, env_cfg)], []
    for _ in range(env.steps_per_episode):
        out = env.step(rng.integers(0, env.n_actions, size=(episodes, env.n_uavs)))
        states.append(normalize_state(out.state, env_cfg))
        rewards.append(out.reward)
    s = np.stack(states, axis=1)
    r = np.stack(rewards, axis=1).astype(np.float32)
    g = discounted_returns(r, np.float32(gamma))
    return {"states": s, "rewards": r, "returns": g}


def fb_seconds(model: nn.Module, dim: int, reps: int = 5) -> float:
    x = torch.rand(32, dim)
    times = []
    for _ in range(reps + 1):
        t0 = time.process_time()
        model(x).sum().backward()
        times.append(time.process_time() - t0)
    model.zero_grad()
    return float(np.median(times[1:]))


def fit(model: nn.Module, data: dict, train: slice, gamma: float, mode: str, steps: int, lr: float,
        batch: int, seed: int) -> None:
    """Adam on MSE to G_t (mc) or to r_t + gamma V(s_{t+1}) held constant (td)."""
    gen = np.random.default_rng(seed)
    s = torch.from_numpy(data["states"][train])            # (E, T+1, D)
    r = torch.from_numpy(data["rewards"][train])
    g = torch.from_numpy(data["returns"][train])
    e, t = r.shape
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    for _ in range(steps):
        ei, ti = gen.integers(0, e, batch), gen.integers(0, t, batch)
        v = model(s[ei, ti])
        if mode == "mc":
            target = g[ei, ti]
        else:
            with torch.no_grad():
                target = r[ei, ti] + gamma * model(s[ei, ti + 1])
        loss = torch.mean((v - target) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()


def evaluate(model: nn.Module, data: dict, part: slice) -> dict[str, float]:
    s = torch.from_numpy(data["states"][part][:, :-1])
    g = data["returns"][part]
    with torch.no_grad():
        v = model(s.reshape(-1, s.shape[-1])).reshape(g.shape).numpy()
    return {"r2": r2(v, g), "mean": float(v.mean()), "jump": float(np.diff(v, axis=1).std())}


def main_diagnose(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="critic_check.py diagnose", description=DIAGNOSE_DOC)
    p.add_argument("--config", default="config/default.yaml")
    p.add_argument("--episodes", type=int, default=12, help="random-walk episodes (a quarter held out)")
    p.add_argument("--steps", type=int, default=400, help="Adam steps per fit")
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--modes", nargs="+", default=["mc", "td"], choices=["mc", "td"])
    p.add_argument("--only", nargs="+", default=None, help="candidate names (default: all), or 'mlp'")
    p.add_argument("--out", default="bench/results/critic_fit.json")
    a = p.parse_args(argv)
    if a.episodes < 4 or a.steps < 1 or a.batch < 1:
        p.error("--episodes must be >= 4, --steps and --batch >= 1")
    names = a.only or [*CANDIDATES, "mlp"]
    unknown = [n for n in names if n not in CANDIDATES and n != "mlp"]
    if unknown:
        p.error(f"unknown candidates {unknown}; known: {[*CANDIDATES, 'mlp']}")
    torch.set_num_threads(1)
    env_cfg = load_env_config(a.config)
    base = load_section(a.config, "critic", QNNConfig)
    gamma = load_section(a.config, "training", TrainingConfig).gamma
    data = collect_walk(env_cfg, gamma, a.episodes, a.seed)
    dim = data["states"].shape[-1]
    held = max(1, a.episodes // 4)
    train, test = slice(0, a.episodes - held), slice(a.episodes - held, a.episodes)
    g = data["returns"]
    print(f"{a.episodes} episodes x {g.shape[1]} steps; returns mean {g.mean():.2f} std {g.std():.2f} "
          f"max {g.max():.2f}; return jump std {np.diff(g[test], axis=1).std():.3f}")
    rows = []
    q_params = None
    for name in names:
        for mode in a.modes:
            torch.manual_seed(a.seed)
            if name == "mlp":
                hidden = matched_hidden(dim, 1, q_params or 1200)
                model, lr, cfg = ClassicalCritic(dim, hidden), 0.01, {"hidden": hidden}
                z_std = None
            else:
                over, readout, bias, lr = CANDIDATES[name]
                qcfg = dataclasses.replace(base, **over)
                model = ScratchCritic(qcfg, dim, readout, bias)
                cfg = {**over, "readout": readout, "bias": bias}
                with torch.no_grad():
                    z = model.z(torch.from_numpy(data["states"][test][:, :-1].reshape(-1, dim)))
                z_std = float(z.std())
            n_params = sum(x.numel() for x in model.parameters())
            if name in ("old", "profile"):
                q_params = n_params
            sec = fb_seconds(model, dim)
            t0 = time.process_time()
            fit(model, data, train, gamma, mode, a.steps, lr, a.batch, a.seed)
            fit_s = time.process_time() - t0
            row = {"name": name, "mode": mode, "config": cfg, "parameters": n_params, "fb32_s": sec,
                   "fit_s": fit_s, "z_std_init": z_std, "train": evaluate(model, data, train),
                   "test": evaluate(model, data, test)}
            rows.append(row)
            zs = "   -  " if z_std is None else f"{z_std:6.3f}"
            print(f"{name:16s} {mode:3s} params {n_params:5d} fb32 {sec * 1e3:7.1f} ms  z_std0 {zs}  "
                  f"R2 train {row['train']['r2']:7.3f} test {row['test']['r2']:7.3f}  "
                  f"mean {row['test']['mean']:6.2f} jump {row['test']['jump']:6.3f}  ({fit_s:.0f} s)",
                  flush=True)
    result = {"bench": "critic_fit", "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "config": a.config, "episodes": a.episodes, "steps": a.steps, "batch": a.batch,
              "seed": a.seed, "gamma": gamma,
              "returns": {"mean": float(g.mean()), "std": float(g.std()), "max": float(g.max()),
                          "jump": float(np.diff(g[test], axis=1).std())},
              "rows": rows}
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    print(f"wrote {out}")
    return 0


CHECK_DOC = "held-out R^2 of the profile's critics on a fixed policy's Monte-Carlo returns"
DIAGNOSE_DOC = "supervised and TD(0) fits of candidate quantum-critic configurations on random-walk data"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    commands = {"check": main_check, "diagnose": main_diagnose}
    if not argv or argv[0] not in commands:
        print(__doc__.split("``check``")[0].rstrip(), file=sys.stderr)
        print("usage: critic_check.py {check,diagnose} [options] (--help after the subcommand)",
              file=sys.stderr)
        return 2
    return commands[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main())
