"""Replay buffer D: FIFO, uniform sampling, validation, state round trip."""

import numpy as np
import pytest
import torch

from qmacn_ros.learning import ReplayBuffer

M, OBS, STATE = 2, 3, 4


def transition(value: float, n: int | None = None):
    lead = () if n is None else (n,)
    vals = value if n is None else value + np.arange(n)
    v = np.asarray(vals, dtype=np.float64)
    return dict(
        state=np.ones((*lead, STATE)) * v[..., None] if n else np.full(STATE, value),
        observations=np.ones((*lead, M, OBS)) * v[..., None, None] if n else np.full((M, OBS), value),
        actions=np.zeros((*lead, M), np.int64),
        reward=v,
        next_state=np.zeros((*lead, STATE)),
        next_observations=np.zeros((*lead, M, OBS)),
        terminal=np.zeros(lead, bool) if n else False,
    )


def test_fifo_keeps_the_newest_transitions():
    buf = ReplayBuffer(3, STATE, M, OBS, seed=0)
    for i in range(5):
        buf.add(**transition(float(i)))
    assert len(buf) == 3
    rewards = set(buf.sample(200).reward.tolist())
    assert rewards == {2.0, 3.0, 4.0}


def test_batched_add_equals_sequential_add():
    a, b = ReplayBuffer(10, STATE, M, OBS, seed=1), ReplayBuffer(10, STATE, M, OBS, seed=1)
    a.add(**transition(0.0, n=7))
    for i in range(7):
        b.add(**transition(float(i)))
    sa, sb = a.sample(50), b.sample(50)
    assert torch.equal(sa.reward, sb.reward) and torch.equal(sa.state, sb.state)


def test_sampling_is_uniform():
    buf = ReplayBuffer(4, STATE, M, OBS, seed=2)
    buf.add(**transition(0.0, n=4))
    counts = np.bincount(buf.sample(40_000).reward.numpy().astype(int), minlength=4)
    expected = 10_000
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 16.27  # chi-square, 3 dof, p = 0.001


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("state", np.zeros(STATE + 1), "state"),
        ("actions", np.array([0, 5]), "actions"),
        ("actions", np.array([0.0, 1.0]), "actions"),
        ("reward", np.nan, "reward"),
        ("next_observations", np.full((M, OBS), np.inf), "next_observations"),
    ],
)
def test_invalid_transition_names_the_field(field, value, match):
    buf = ReplayBuffer(4, STATE, M, OBS)
    t = transition(1.0)
    t[field] = value
    with pytest.raises(ValueError, match=match):
        buf.add(**t)
    assert len(buf) == 0


def test_state_dict_round_trip_continues_identically():
    a = ReplayBuffer(5, STATE, M, OBS, seed=3)
    a.add(**transition(0.0, n=8))
    a.sample(3)
    b = ReplayBuffer(5, STATE, M, OBS, seed=99)
    b.load_state_dict(a.state_dict())
    a.add(**transition(10.0))
    b.add(**transition(10.0))
    assert torch.equal(a.sample(20).reward, b.sample(20).reward)


def test_empty_buffer_cannot_be_sampled():
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, STATE, M, OBS).sample(1)
