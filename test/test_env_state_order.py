"""env.normalize.state_order: the canonical state is the state up to a relabelling of the users."""

from __future__ import annotations

import numpy as np
import pytest

from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.env.normalize import canonical_state, normalize_state
from qmacn_ros.schema import ConfigError, replace

DEFAULT = "config/default.yaml"


def _canonical(cfg):
    return replace(cfg, "env", normalize=replace(cfg.normalize, "env.normalize", state_order="canonical"))


def test_canonical_state_by_hand():
    """M = 2, N = 3: UAV 0 serves users 2 (q 0.5) and 0 (q 0.9); UAV 1 serves user 1 (q 0.2)."""
    c = [1, 0, 1, 0, 1, 0]
    q = [0.9, 0, 0.5, 0, 0.2, 0]
    out = canonical_state(np.array(c + q, dtype=float), 2, 3)
    np.testing.assert_array_equal(out, [1, 1, 0, 1, 0, 0, 0.9, 0.5, 0, 0.2, 0, 0])


def test_canonical_state_is_invariant_to_relabelling_the_users():
    assert load_env_config(DEFAULT).normalize.state_order == "canonical"          # the default profile
    assert load_env_config("config/paper.yaml").normalize.state_order == "user"  # the literal one
    cfg = replace(load_env_config(DEFAULT), "env", normalize={"state_order": "user"})
    env = MobileAccessEnv(cfg, 4)
    out = env.reset(episode_seeds=[1, 2, 3, 4])
    rng = np.random.default_rng(0)
    for _ in range(20):
        out = env.step(rng.integers(0, 5, (4, 4)))
    assert out.state[:, :100].sum() > 0
    m, n = 4, 25
    perm = rng.permutation(n)
    c = out.state[:, :100].reshape(4, m, n)[..., perm].reshape(4, 100)
    q = out.state[:, 100:].reshape(4, m, n)[..., perm].reshape(4, 100)
    relabelled = np.concatenate([c, q], axis=1)
    assert not np.array_equal(relabelled, out.state)
    ccfg = _canonical(cfg)
    np.testing.assert_array_equal(normalize_state(relabelled, ccfg), normalize_state(out.state, ccfg))
    # same per-UAV counts and qualities as the user order, and the same values once sorted
    user = normalize_state(out.state, cfg).reshape(4, 2, m, n)
    canon = normalize_state(out.state, ccfg).reshape(4, 2, m, n)
    np.testing.assert_allclose(canon.sum(-1), user.sum(-1), rtol=1e-6)
    np.testing.assert_array_equal(canon, -np.sort(-user, axis=-1))
    # served users first: the c row is ones then zeros, and q > 0 exactly there
    assert np.all(np.diff(canon[:, 0], axis=-1) <= 0)
    np.testing.assert_array_equal(canon[:, 1] > 0, canon[:, 0] == 1)


def test_state_order_is_validated():
    cfg = load_env_config(DEFAULT)
    with pytest.raises(ConfigError, match=r"env\.normalize\.state_order"):
        replace(cfg, "env", normalize={"state_order": "sorted"})
