"""training.reward_scale: 'auto' maps the return bound onto the critic's range; the TD target scales r."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from qmacn_ros.env.bounds import reward_upper_bound
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning import Batch, CTDELearner, TrainingConfig
from qmacn_ros.schema import ConfigError, build, replace

ROOT = Path(__file__).resolve().parents[1]


class ConstantCritic(torch.nn.Module):
    def __init__(self, value: float) -> None:
        super().__init__()
        self.v = torch.nn.Parameter(torch.tensor(value))

    def forward(self, x):
        return self.v.expand(x.shape[0])


class Actor(torch.nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.w = torch.nn.Parameter(torch.zeros(5))

    def forward(self, x):
        return self.w.expand(x.shape[0], 5)


def test_auto_scale_puts_the_largest_return_at_beta_c() -> None:
    project = load_config(ROOT / "config" / "default.yaml")
    assert project.training.reward_scale == "auto"
    resolved = project.training.resolved(project.env, project.critic.beta)
    r_max = reward_upper_bound(project.env)  # w_c N q_max, derived in env/bounds.py
    # the largest discounted return r_max / (1 - gamma), scaled, is exactly beta_c
    assert resolved.reward_scale * r_max / (1 - resolved.gamma) == pytest.approx(project.critic.beta)
    assert resolved.reward_scale == pytest.approx(10.0 * 0.02 / r_max)
    assert resolved.resolved(project.env, 99.0) is resolved  # a number stays as it is
    paper = load_config(ROOT / "config" / "paper.yaml")
    assert paper.training.reward_scale == 1.0  # the paper's literal targets stay selectable


def test_unresolved_auto_and_bad_values_are_rejected() -> None:
    with pytest.raises(ValueError, match="reward_scale"):
        CTDELearner([Actor()], ConstantCritic(0.0), TrainingConfig(reward_scale="auto"))
    for bad in (0.0, -1.0, "automatic"):
        with pytest.raises(ConfigError, match=r"training\.reward_scale"):
            build(TrainingConfig, {"reward_scale": bad}, "training")


def test_td_target_uses_the_scaled_reward() -> None:
    tc = replace(TrainingConfig(), "training", reward_scale=0.25, gamma=0.5, learning_starts=32)
    learner = CTDELearner([Actor()], ConstantCritic(2.0), tc)
    batch = Batch(state=torch.zeros(3, 2), observations=torch.zeros(3, 1, 7),
                  actions=torch.zeros(3, 1, dtype=torch.int64), reward=torch.tensor([4.0, 8.0, 0.0]),
                  next_state=torch.zeros(3, 2), next_observations=torch.zeros(3, 1, 7),
                  terminal=torch.tensor([False, False, True]))
    delta = learner.td_error(batch)
    # 0.25 r + 0.5 * 2 * not_terminal - 2
    torch.testing.assert_close(delta, torch.tensor([0.25 * 4 + 1 - 2, 0.25 * 8 + 1 - 2, 0.0 - 2]))
