"""The default profile's quantum critic can fit a value function (docs/quantum.md, "Critic trainability").

With the old critic section (input_scale = pi) every binary c_mn entry flipped a qubit fully and
V_phi(s) was a scrambled function of the state: it memorised training states and failed on held-out
ones (held-out R^2 of about -10 on the synthetic target below; -5.5 on random-walk returns in
scripts/critic_check.py diagnose). These tests pin the property the fix relies on.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumCritic
from qmacn_ros.schema import load_section

ROOT = Path(__file__).resolve().parents[1]
STATE_DIM = 200  # default env: 2 M N with M = 4, N = 25


def profile_critic(name: str = "default") -> QNNConfig:
    return load_section(ROOT / "config" / f"{name}.yaml", "critic", QNNConfig)


def synthetic_values(n: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """States [c (binary, 10 % ones), q = c * U(0,1)] and a linear target of mean 6, std 2."""
    g = torch.Generator().manual_seed(seed)
    c = (torch.rand(n, STATE_DIM // 2, generator=g) < 0.1).float()
    q = torch.rand(n, STATE_DIM // 2, generator=g) * c
    w = torch.randn(STATE_DIM // 2, generator=g)
    y = (c + q) @ w
    return torch.cat([c, q], 1), 6.0 + (y - y.mean()) / y.std() * 2.0


def held_out_r2(config: QNNConfig, steps: int = 200) -> float:
    """Adam (lr 0.02, batches of 32) on 192 states for ``steps`` steps; R^2 on 64 other states."""
    torch.manual_seed(0)
    x, y = synthetic_values(256, seed=1)
    critic = QuantumCritic(config, STATE_DIM)
    opt = torch.optim.Adam(critic.parameters(), lr=0.02)
    g = torch.Generator().manual_seed(2)
    for _ in range(steps):
        i = torch.randint(0, 192, (32,), generator=g)
        loss = torch.mean((critic(x[i]) - y[i]) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        v = critic(x[192:])
    return float(1.0 - torch.mean((v - y[192:]) ** 2) / y[192:].var())


@pytest.mark.parametrize("profile", ["default", "paper"])
def test_profile_critic_bounds_the_jump_of_one_flipped_entry(profile: str) -> None:
    # |d<Z0>| <= |d angle| (||RX(a) - RX(b)|| = 2|sin((a-b)/4)| <= |a-b|/2, and a unit-vector change
    # of norm e moves <Z0> by at most 2e), so flipping one input in {0, 1} moves V by at most
    # beta * input_scale. The profiles keep that below 1 (returns change by ~0.08 per step).
    cfg = profile_critic(profile)
    bound = cfg.beta * cfg.input_scale
    assert bound <= 1.0
    torch.manual_seed(3)
    critic = QuantumCritic(cfg, STATE_DIM)
    x, _ = synthetic_values(8, seed=4)
    flipped = x.repeat_interleave(STATE_DIM // 2, 0)
    idx = torch.arange(flipped.shape[0])
    flipped[idx, idx % (STATE_DIM // 2)] = 1.0 - flipped[idx, idx % (STATE_DIM // 2)]
    with torch.no_grad():
        jump = critic(flipped) - critic(x).repeat_interleave(STATE_DIM // 2, 0)
    assert jump.abs().max().item() <= bound + 1e-4
    assert jump.abs().max().item() > 0.01 * bound  # the inputs do reach the output


def test_default_critic_generalises_and_the_old_encoding_does_not() -> None:
    cfg = profile_critic()
    new = held_out_r2(cfg)
    old = held_out_r2(dataclasses.replace(cfg, input_scale=math.pi))
    assert new > 0.0      # measured 0.15: better than the mean on unseen states
    assert old < -1.0     # measured -10.7: the scrambled function of the old section
