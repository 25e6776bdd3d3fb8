"""The numpy single-input inference path (qmacn_ros.quantum.fast) against the torch forward pass."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from qmacn_ros.learning.ctde import act
from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.circuit import reference_probabilities
from qmacn_ros.quantum.fast import softmax
from qmacn_ros.quantum.networks import FUSED_MAX_QUBITS


def _torch_probabilities(actor: QuantumActor, x: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        logits = actor(torch.as_tensor(x, dtype=torch.float32).reshape(1, -1))
        return torch.softmax(logits, dim=-1).double().numpy()[0]


#: float32 outputs; the numpy path multiplies fused block matrices, the torch path runs the native
#: gate-by-gate kernel where it builds: both are within complex64's error of the exact value (<= 1.9e-6
#: for the actor, docs/quantum.md "complex64 error"), so they agree to about twice that
TOL = 4e-6


def _inputs(seed: int, n: int, dim: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.5, 1.5, size=(n, dim)).astype(np.float32)


CONFIGS = [
    (QNNConfig(), 7, 5),  # the default profile's actor: 2 chunks, zero-padded last chunk
    (QNNConfig(qubits=3, layers=2, encoding="ry", entangler="cnot", beta=1.5), 7, 4),
    (QNNConfig(qubits=2, layers=4, encoding="rz", entangler="cz"), 5, 3),
    (QNNConfig(qubits=5, layers=1, precision="complex128", init_scale=1.0), 12, 5),
    (QNNConfig(qubits=1, layers=3, encoding="ry"), 2, 1),
]


@pytest.mark.parametrize(("config", "input_dim", "n_actions"), CONFIGS)
def test_numpy_path_equals_the_torch_forward(config, input_dim, n_actions):
    torch.manual_seed(1)
    actor = QuantumActor(config, input_dim, n_actions)
    assert actor.fast_inference
    xs = _inputs(2, 16, input_dim)
    tol = TOL
    with torch.no_grad():
        expected = actor.expectations(torch.from_numpy(xs)).double().numpy()
    for x, e in zip(xs, expected, strict=True):
        got = actor.expectations_numpy(x)
        assert got.shape == (n_actions,) and got.dtype == np.float32
        np.testing.assert_allclose(got, e, rtol=0, atol=tol)
        p = actor.action_probabilities(x)
        assert p.dtype == np.float64 and p.sum() == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(p, _torch_probabilities(actor, x), rtol=0, atol=tol)


def test_numpy_path_equals_the_gate_by_gate_simulation():
    torch.manual_seed(4)
    critic = QuantumCritic(QNNConfig(qubits=3, layers=2, precision="complex128"), 8)
    x = _inputs(5, 1, 8)
    angles = critic.ansatz.chunked_angles(torch.from_numpy(x).double(), critic.config.input_scale)
    probs = reference_probabilities(critic.ansatz, critic.weights.detach().double(), angles, torch.complex128)
    expected = (probs @ critic.table.double()).numpy()[0]
    np.testing.assert_allclose(critic.expectations_numpy(x[0]), expected, rtol=0, atol=1e-6)
    fast = critic._fast  # the float64 arithmetic itself, before the float32 output
    np.testing.assert_allclose(fast.expectations(x[0].astype(np.float64)), expected, rtol=0, atol=1e-12)


def test_weight_changes_refresh_the_cached_matrices():
    torch.manual_seed(0)
    actor = QuantumActor(QNNConfig(), 7, 5)
    x = _inputs(7, 1, 7)[0]
    before = actor.action_probabilities(x)
    # set_flat_parameters (what an agent does with an ActorParameters packet)
    actor.set_flat_parameters(torch.rand(actor.num_parameters()) * 6 - 3)
    after_set = actor.action_probabilities(x)
    assert np.abs(after_set - before).max() > 1e-3
    np.testing.assert_allclose(after_set, _torch_probabilities(actor, x), rtol=0, atol=TOL)
    # load_state_dict (a checkpoint)
    other = QuantumActor(QNNConfig(), 7, 5)
    actor.load_state_dict(other.state_dict())
    loaded = actor.action_probabilities(x)
    np.testing.assert_allclose(loaded, _torch_probabilities(other, x), rtol=0, atol=TOL)
    # an optimizer step (in place)
    opt = torch.optim.SGD(actor.parameters(), lr=0.5)
    actor(torch.from_numpy(x)).sum().backward()
    opt.step()
    stepped = actor.action_probabilities(x)
    assert np.abs(stepped - _torch_probabilities(other, x)).max() > 1e-4
    np.testing.assert_allclose(stepped, _torch_probabilities(actor, x), rtol=0, atol=TOL)


@pytest.mark.parametrize("config", [QNNConfig(qubits=2, layers=1, shots=64),
                                    QNNConfig(qubits=2, layers=1, depolarizing=0.05),
                                    QNNConfig(qubits=2, layers=1, amplitude_damping=0.1)])
def test_shots_and_noise_fall_back_to_the_torch_forward(config):
    torch.manual_seed(0)
    actor = QuantumActor(config, 3, 3)
    assert not actor.fast_inference
    x = _inputs(8, 1, 3)[0]
    torch.manual_seed(123)  # shot sampling draws from torch's RNG: the same draws on both paths
    expected = _torch_probabilities(actor, x)
    torch.manual_seed(123)
    np.testing.assert_array_equal(actor.action_probabilities(x), expected)
    torch.manual_seed(123)
    with torch.no_grad():
        e = actor.expectations(torch.from_numpy(x)).numpy()
    torch.manual_seed(123)
    np.testing.assert_array_equal(actor.expectations_numpy(x), e)


def test_unfused_circuits_fall_back_to_the_torch_forward():
    torch.manual_seed(0)
    actor = QuantumActor(QNNConfig(qubits=FUSED_MAX_QUBITS + 1, layers=1, entangler="cnot"), 3, 2)
    assert actor.fused is None and not actor.fast_inference
    x = _inputs(9, 1, 3)[0]
    np.testing.assert_array_equal(actor.action_probabilities(x), _torch_probabilities(actor, x))


def test_bad_inputs_are_rejected():
    actor = QuantumActor(QNNConfig(), 7, 5)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        actor.action_probabilities(np.zeros(6))
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        actor.expectations_numpy(np.zeros((1, 7)))
    with pytest.raises(ValueError, match="NaN or infinite"):
        actor.action_probabilities(np.array([0, 0, np.nan, 0, 0, 0, 0]))


def test_softmax_by_hand():
    p = softmax(np.array([0.0, np.log(3.0)]))
    np.testing.assert_allclose(p, [0.25, 0.75], rtol=0, atol=1e-15)
    assert softmax(np.array([1000.0, 1000.0])).tolist() == [0.5, 0.5]  # no overflow


@pytest.mark.parametrize("selection", ["argmax", "sample"])
def test_agent_choice_on_the_numpy_path_agrees_with_the_offline_act(selection):
    from qmacn_ros.fleet.policy import choose

    torch.manual_seed(3)
    actor = QuantumActor(QNNConfig(), 7, 5)
    obs = _inputs(10, 30, 7)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    for x in obs:
        c = choose(actor, x, 0.3, rng_a, selection)
        assert c.action == act([actor], x[None, None], 0.3, rng_b, selection)[0, 0]
        np.testing.assert_allclose(c.probabilities, _torch_probabilities(actor, x), rtol=0, atol=TOL)
