"""Can the quantum critic fit V(s)? Supervised and TD(0) fits of V_phi on random-walk data.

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

    python scripts/diagnose_critic.py [--config config/default.yaml] [--episodes 12] [--steps 400]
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
from qmacn_ros.env.normalize import normalize_state
from qmacn_ros.learning.classical import ClassicalCritic, matched_hidden
from qmacn_ros.learning.config import TrainingConfig
from qmacn_ros.quantum import QNNConfig
from qmacn_ros.quantum.networks import QuantumNetwork
from qmacn_ros.schema import load_section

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


def collect(env_cfg, gamma: float, episodes: int, seed: int) -> dict[str, np.ndarray]:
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
    g = np.zeros_like(r)
    acc = np.zeros(episodes, dtype=np.float32)
    for t in range(r.shape[1] - 1, -1, -1):
        acc = r[:, t] + gamma * acc
        g[:, t] = acc
    return {"states": s, "rewards": r, "returns": g}


def r2(pred: np.ndarray, target: np.ndarray) -> float:
    return float(1.0 - np.mean((pred - target) ** 2) / np.var(target))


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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    data = collect(env_cfg, gamma, a.episodes, a.seed)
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


if __name__ == "__main__":
    sys.exit(main())
