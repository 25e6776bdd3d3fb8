"""CTDE update (Eqs. delta, l_critic, l_actor), decentralized action selection, epsilon schedule."""

import numpy as np
import pytest
import torch
from torch import nn

from qmacn_ros.learning import Batch, CTDELearner, ReplayBuffer, TrainingConfig, act
from qmacn_ros.schema import ConfigError, build


class LinearCritic(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.w = nn.Parameter(torch.linspace(-0.5, 0.5, dim))

    def forward(self, x):
        return x @ self.w


class LinearActor(nn.Module):
    def __init__(self, dim: int, n_actions: int = 5, scale: float = 0.1) -> None:
        super().__init__()
        w = torch.arange(n_actions * dim, dtype=torch.float32).reshape(n_actions, dim).sin()
        self.W = nn.Parameter(scale * w)

    def forward(self, x):
        return x @ self.W.T


def config(**kw) -> TrainingConfig:
    base = {"learning_starts": 32, "buffer_capacity": 1000}
    base.update(kw)
    return build(TrainingConfig, base, "training")


def make_batch(n=6, m=2, obs=3, state=4, seed=0, terminal=None):
    g = torch.Generator().manual_seed(seed)
    return Batch(
        state=torch.rand(n, state, generator=g),
        observations=torch.rand(n, m, obs, generator=g),
        actions=torch.randint(0, 5, (n, m), generator=g),
        reward=torch.rand(n, generator=g),
        next_state=torch.rand(n, state, generator=g),
        next_observations=torch.rand(n, m, obs, generator=g),
        terminal=torch.zeros(n, dtype=torch.bool) if terminal is None else terminal,
    )


def test_td_error_matches_hand_computation():
    critic = LinearCritic(4)
    learner = CTDELearner([LinearActor(3)], critic, config(gamma=0.9))
    b = make_batch(terminal=torch.tensor([False, True, False, False, True, False]))
    w = critic.w.detach().numpy()
    s, s2, r = b.state.numpy(), b.next_state.numpy(), b.reward.numpy()
    expected = r + 0.9 * (1 - b.terminal.numpy()) * (s2 @ w) - s @ w
    np.testing.assert_allclose(learner.td_error(b).detach().numpy(), expected, rtol=1e-5, atol=1e-6)


def test_first_adam_step_follows_the_hand_derived_gradients():
    """Adam's first step is -lr * sign(g): compare with dL/dphi and -dJ/dtheta derived by hand."""
    critic, actor = LinearCritic(4), LinearActor(3)
    learner = CTDELearner([actor], critic, config(update_scheme="joint", gamma=0.9))
    b = make_batch(m=1)
    w0, W0 = critic.w.detach().clone().numpy(), actor.W.detach().clone().numpy()
    s, s2, r = b.state.numpy(), b.next_state.numpy(), b.reward.numpy()
    delta = r + 0.9 * (s2 @ w0) - s @ w0
    g_critic = np.mean(2 * delta[:, None] * (-s), axis=0)  # d mean(delta^2) / dw, V(s') constant
    o, a = b.observations.numpy()[:, 0], b.actions.numpy()[:, 0]
    logits = o @ W0.T
    p = np.exp(logits - logits.max(1, keepdims=True))
    p /= p.sum(1, keepdims=True)
    onehot = np.eye(5)[a]
    g_actor = -np.mean(delta[:, None, None] * (onehot - p)[:, :, None] * o[:, None, :], axis=0)
    learner.update(b)
    np.testing.assert_array_equal(np.sign(critic.w.detach().numpy() - w0), -np.sign(g_critic))
    np.testing.assert_array_equal(np.sign(actor.W.detach().numpy() - W0), -np.sign(g_actor))


def test_per_agent_scheme_steps_the_critic_once_per_uav():
    actors = [LinearActor(3), LinearActor(3), LinearActor(3)]
    learner = CTDELearner(actors, LinearCritic(4), config(update_scheme="per_agent"))
    learner.update(make_batch(m=3))
    assert learner.critic_optimizer.state_dict()["state"][0]["step"].item() == 3
    assert all(o.state_dict()["state"][0]["step"].item() == 1 for o in learner.actor_optimizers)
    joint = CTDELearner([LinearActor(3)] * 1, LinearCritic(4), config(update_scheme="joint"))
    joint.update(make_batch(m=1))
    assert joint.critic_optimizer.state_dict()["state"][0]["step"].item() == 1
    with pytest.raises(ValueError, match="batches"):
        learner.update([make_batch(m=3)] * 2)


def test_target_network_is_copied_every_period():
    cfg = config(target_network=True, target_update_period=2)
    learner = CTDELearner([LinearActor(3)], LinearCritic(4), cfg)
    initial = learner.target_critic.w.detach().clone()
    learner.update(make_batch(m=1))
    assert torch.equal(learner.target_critic.w, initial)
    learner.update(make_batch(m=1, seed=1))
    assert torch.equal(learner.target_critic.w, learner.critic.w.detach())


def test_gradient_clipping_bounds_the_step():
    big = make_batch(m=1)
    big = Batch(**{**big.__dict__, "reward": big.reward * 1e6})
    cfg = config(grad_clip_norm=1e-3, update_scheme="joint")
    learner = CTDELearner([LinearActor(3)], LinearCritic(4), cfg)
    learner.update(big)  # clipping does not change Adam's first step sign but must not fail
    assert torch.isfinite(learner.critic.w).all()


def test_learns_a_contextual_bandit():
    """Reward 1 when agent m picks the action indexed by the hot feature of o_m: the policy must learn it."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    m_count, n = 2, 2000
    hot = rng.integers(0, 5, size=(n, m_count))
    obs = np.eye(5)[hot].astype(np.float32)
    actions = rng.integers(0, 5, size=(n, m_count))
    reward = (actions == hot).mean(axis=1).astype(np.float32)
    buf = ReplayBuffer(n, 1, m_count, 5, seed=0)
    buf.add(np.ones((n, 1)), obs, actions, reward, np.ones((n, 1)), obs, np.ones(n, bool))
    actors = [LinearActor(5, scale=0.0) for _ in range(m_count)]
    cfg = config(lr_actor=0.05, lr_critic=0.05, batch_size=64, learning_starts=64)
    learner = CTDELearner(actors, LinearCritic(1), cfg)
    for _ in range(300):
        learner.update_from(buf, rng)
    greedy = act(actors, np.eye(5, dtype=np.float32)[:, None].repeat(m_count, 1), 0.0, rng)
    np.testing.assert_array_equal(greedy, np.arange(5)[:, None].repeat(m_count, 1))


def test_act_is_decentralized_and_greedy_at_zero_epsilon():
    actors = [LinearActor(3, scale=1.0), LinearActor(3, scale=2.0)]
    obs = np.random.default_rng(1).random((50, 2, 3)).astype(np.float32)
    a = act(actors, obs, 0.0, np.random.default_rng(0))
    for m in range(2):
        logits = (torch.from_numpy(obs[:, m]) @ actors[m].W.T).detach()
        np.testing.assert_array_equal(a[:, m], logits.argmax(1).numpy())
    changed = obs.copy()
    changed[:, 1] += 5.0  # agent 1's observation must not affect agent 0's action
    np.testing.assert_array_equal(act(actors, changed, 0.0, np.random.default_rng(0))[:, 0], a[:, 0])


def test_act_epsilon_one_is_uniform_and_sampling_follows_softmax():
    actors = [LinearActor(3, scale=1.0)]
    obs = np.tile(np.array([[[0.3, 0.6, 0.9]]], np.float32), (40_000, 1, 1))
    u = act(actors, obs, 1.0, np.random.default_rng(0))
    assert (((np.bincount(u[:, 0], minlength=5) - 8000) ** 2) / 8000).sum() < 18.47  # chi2 4 dof, p=0.001
    s = act(actors, obs, 0.0, np.random.default_rng(1), selection="sample")
    p = torch.softmax(torch.from_numpy(obs[0, 0]) @ actors[0].W.T, -1).detach().numpy()
    expected = 40_000 * p
    assert (((np.bincount(s[:, 0], minlength=5) - expected) ** 2) / expected).sum() < 18.47
    walk = act(None, obs[:10], 0.0, np.random.default_rng(2))
    assert walk.shape == (10, 1) and walk.max() < 5


def test_epsilon_per_row():
    actors = [LinearActor(3, scale=1.0)]
    obs = np.random.default_rng(1).random((2000, 1, 3)).astype(np.float32)
    eps = np.where(np.arange(2000) < 1000, 0.0, 1.0)
    a = act(actors, obs, eps, np.random.default_rng(0))
    greedy = act(actors, obs, 0.0, np.random.default_rng(0))
    assert np.array_equal(a[:1000], greedy[:1000]) and (a[1000:] != greedy[1000:]).mean() > 0.6


def test_epsilon_schedule():
    cfg = config()
    assert cfg.epsilon(0, 0, 180) == pytest.approx(0.275)
    assert cfg.epsilon(1, 20, 180) == pytest.approx(0.275 - 5e-5 * 200)
    assert cfg.epsilon(100, 0, 180) == pytest.approx(0.01)
    ep = config(epsilon_decay_unit="episode")
    assert ep.epsilon(1000, 100, 180) == pytest.approx(0.275 - 0.05)


@pytest.mark.parametrize(("key", "value", "match"), [
    ("gamma", 1.0, "training.gamma"), ("epsilon_min", 0.5, "training.epsilon_min"),
    ("update_scheme", "both", "training.update_scheme"), ("learning_starts", 2, "training.learning_starts"),
    ("lr_actor", 0, "training.lr_actor"), ("typo", 1, "training.typo"),
])
def test_bad_training_config_names_the_key(key, value, match):
    with pytest.raises(ConfigError, match=match):
        build(TrainingConfig, {key: value}, "training")
