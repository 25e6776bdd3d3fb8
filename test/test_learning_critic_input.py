"""training.critic_input: the paper's full state (default) or a per-UAV summary of fixed size in N."""

from dataclasses import fields
from pathlib import Path

import pytest
import torch

from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning import Batch, BatchedLearner, CTDELearner, NetworkSizes, TrainingConfig
from qmacn_ros.learning.algorithms import build_networks
from qmacn_ros.learning.critic_input import SummarizedCritic, UavSummary
from qmacn_ros.quantum import QuantumCritic
from qmacn_ros.schema import ConfigError, build, replace

ROOT = Path(__file__).resolve().parents[1]


def state(c: list[list[float]], q: list[list[float]]) -> torch.Tensor:
    return torch.tensor([[v for row in c + q for v in row]], dtype=torch.float32)


def test_summary_by_hand():
    # M = 2, N = 3, H = 3 bins of q: [0, 1/3), [1/3, 2/3), [2/3, 1]
    s = state([[1, 0, 1], [0, 1, 0]], [[0.2, 0.0, 0.95], [0.0, 1.0, 0.0]])
    out = UavSummary(2, 12, 3)(s)
    third = 1 / 3
    expected = [1.15 / 3, third, 0, third,  # UAV 0: mean q, q = 0.2 in bin 0, q = 0.95 in bin 2
                1.0 / 3, 0, 0, third]       # UAV 1: q = 1 falls in the last bin
    assert out.shape == (1, 8)
    assert torch.allclose(out[0], torch.tensor(expected), atol=1e-7)


def random_states(b: int, m: int, n: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    owner = torch.randint(-1, m, (b, n), generator=g)  # each user served by at most one UAV (-1: none)
    c = (owner[:, None, :] == torch.arange(m)[None, :, None]).float()
    q = c * torch.rand(b, m, n, generator=g)
    return torch.cat([c.reshape(b, m * n), q.reshape(b, m * n)], dim=1)


def test_summary_shape_and_invariant_to_user_order():
    m, n, bins = 3, 40, 4
    s = random_states(16, m, n)
    summary = UavSummary(m, 2 * m * n, bins)
    out = summary(s)
    assert out.shape == (16, m * (1 + bins)) and summary.output_dim == m * (1 + bins)
    perm = torch.randperm(n, generator=torch.Generator().manual_seed(1))
    c, q = s[:, : m * n].reshape(16, m, n), s[:, m * n:].reshape(16, m, n)
    shuffled = torch.cat([c[:, :, perm].reshape(16, -1), q[:, :, perm].reshape(16, -1)], dim=1)
    assert not torch.equal(shuffled, s)
    assert torch.allclose(summary(shuffled), out, atol=1e-7, rtol=0)
    # the bins of a UAV sum to its served fraction
    per_uav = out.reshape(16, m, 1 + bins)
    assert torch.allclose(per_uav[..., 1:].sum(-1), c.mean(-1), atol=1e-6)


def test_summary_refuses_a_state_that_is_not_2mn():
    with pytest.raises(ValueError, match="2 M N"):
        UavSummary(4, 202, 3)
    with pytest.raises(ValueError, match=r"\(\.\.\., 24\)"):
        UavSummary(2, 24, 3)(torch.zeros(1, 20))


def test_full_state_is_the_default():
    assert TrainingConfig().critic_input == "full"
    project = load_config(ROOT / "config" / "default.yaml")
    assert project.training.critic_input == "full"
    sizes = NetworkSizes(4, 7, 200, 5)
    _, critic = build_networks("qmacn", project.actor, project.critic, project.training, sizes, seed=0)
    assert type(critic) is QuantumCritic and critic.input_dim == 200


def test_critic_input_is_validated():
    with pytest.raises(ConfigError, match=r"training\.critic_input"):
        build(TrainingConfig, {"critic_input": "grid"}, "training")
    with pytest.raises(ConfigError, match=r"training\.critic_summary_bins"):
        build(TrainingConfig, {"critic_summary_bins": 0}, "training")


@pytest.mark.parametrize("algo", ["qmacn", "cmarl"])
def test_summarized_critic_depth_does_not_grow_with_users(algo):
    project = load_config(ROOT / "config" / "default.yaml")
    tc = replace(project.training, "training", critic_input="uav_summary", reward_scale=1.0)
    shapes = set()
    for n in (25, 400):
        sizes = NetworkSizes(4, 7, 2 * 4 * n, 5)
        _, critic = build_networks(algo, project.actor, project.critic, tc, sizes, seed=0)
        assert isinstance(critic, SummarizedCritic) and critic.input_dim == 2 * 4 * n
        assert critic.critic.input_dim == 4 * (1 + tc.critic_summary_bins)
        assert critic(random_states(5, 4, n)).shape == (5,)
        shapes.add((critic.num_parameters(), critic.critic.architecture()))
    assert len(shapes) == 1  # the same network at N = 25 and N = 400


def test_summarized_critic_trains_batched_as_alone():
    project = load_config(ROOT / "config" / "default.yaml")
    tc = replace(project.training, "training", critic_input="uav_summary", reward_scale=1.0,
                 update_scheme="joint")
    m, n, b = 2, 10, 8
    sizes = NetworkSizes(m, 2 + m + 1, 2 * m * n, 5)

    def learner(seed: int) -> CTDELearner:
        actors, critic = build_networks("qmacn", project.actor, project.critic, tc, sizes, seed=seed)
        return CTDELearner(actors, critic, tc)

    g = torch.Generator().manual_seed(3)
    batch = Batch(random_states(b, m, n, 1), torch.rand(b, m, sizes.obs_dim, generator=g),
                  torch.randint(0, 5, (b, m), generator=g), torch.rand(b, generator=g),
                  random_states(b, m, n, 2), torch.rand(b, m, sizes.obs_dim, generator=g),
                  torch.zeros(b, dtype=torch.bool))
    alone = [learner(seed) for seed in (0, 1)]
    together = [learner(seed) for seed in (0, 1)]
    before = alone[0].critic.get_flat_parameters()
    for lr in alone:
        lr.update(batch)
    pair = Batch(**{f.name: torch.stack([getattr(batch, f.name)] * 2) for f in fields(batch)})
    BatchedLearner(together).update([pair])
    assert not torch.equal(alone[0].critic.get_flat_parameters(), before)
    for a, t in zip(alone, together, strict=True):
        assert torch.allclose(a.critic.get_flat_parameters(), t.critic.get_flat_parameters(), atol=1e-6)
