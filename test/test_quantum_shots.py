"""Finite-shot measurement: unbiased, variance (1 - <Z>^2) / S."""

from __future__ import annotations

import itertools
import math

import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor
from qmacn_ros.quantum.shots import estimate


def one_qubit(shots: int) -> QuantumActor:
    net = QuantumActor(QNNConfig(qubits=1, layers=1, shots=shots, input_scale=1.0), 1, 1)
    net.set_flat_parameters(torch.zeros(3))  # U3(0, 0, 0) = I: the circuit is RX(x), <Z> = cos x
    return net


@pytest.mark.parametrize("shots", [50, 400])
def test_shot_estimates_are_unbiased_with_binomial_variance(shots: int) -> None:
    torch.manual_seed(shots)
    theta = 1.1
    reps = 4000
    est = one_qubit(shots).expectations(torch.full((reps, 1), theta))[:, 0].double()
    mean, var = math.cos(theta), (1 - math.cos(theta) ** 2) / shots
    assert abs(est.mean().item() - mean) < 4 * math.sqrt(var / reps)
    # sample variance of 4000 draws: relative standard error ~ sqrt(2/4000) = 2.2 %
    assert est.var().item() == pytest.approx(var, rel=0.12)
    # the estimate takes only the values 1 - 2k/S
    k = (1 - est) * shots / 2
    torch.testing.assert_close(k, k.round(), atol=1e-4, rtol=0)


def test_variance_shrinks_as_one_over_shots() -> None:
    torch.manual_seed(0)
    probs = torch.tensor([[0.3, 0.1, 0.4, 0.2]]).repeat(3000, 1)
    table = torch.tensor([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])
    exact = probs[0] @ table
    v = [estimate(probs, table, s).var(0) for s in (25, 100, 400)]
    for small, big in itertools.pairwise(v):
        torch.testing.assert_close(small / big, torch.full((2,), 4.0), rtol=0.15, atol=0)
    torch.testing.assert_close(estimate(probs, table, 400).mean(0), exact, atol=0.01, rtol=0)


def test_straight_through_gradient_is_the_exact_gradient() -> None:
    torch.manual_seed(1)
    exact = QuantumActor(QNNConfig(qubits=2, layers=2), 3, 3)
    noisy = QuantumActor(QNNConfig(qubits=2, layers=2, shots=100), 3, 3)
    noisy.load_state_dict(exact.state_dict())
    x = torch.rand(4, 3)
    exact(x).sum().backward()
    out = noisy(x)
    out.sum().backward()
    torch.testing.assert_close(noisy.weights.grad, exact.weights.grad)
    assert not torch.allclose(out, exact(x))
