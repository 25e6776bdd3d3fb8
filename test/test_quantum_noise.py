"""Depolarizing and amplitude-damping noise against analytic single-qubit results."""

from __future__ import annotations

import math

import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, engine, gates
from qmacn_ros.quantum.circuit import noise_kraus

C = torch.complex128


def rx_then(theta: float, p: float, gamma: float) -> torch.Tensor:
    rho = torch.zeros(2, 2, dtype=C)
    rho[0, 0] = 1
    rho = engine.apply_gate_dm(rho, gates.rx(torch.tensor(theta, dtype=torch.float64)), (0,), 1)
    for channel in noise_kraus(p, gamma, C):
        rho = engine.apply_channel_dm(rho, channel, 0, 1)
    return rho


@pytest.mark.parametrize("theta", [0.0, 0.9, 2.5])
def test_single_qubit_channels(theta: float) -> None:
    p, g = 0.12, 0.3
    # depolarizing: the Bloch vector shrinks by 1 - 4p/3
    rho = rx_then(theta, p, 0.0)
    assert (rho[0, 0] - rho[1, 1]).real.item() == pytest.approx((1 - 4 * p / 3) * math.cos(theta), abs=1e-12)
    assert (2 * rho[0, 1].imag).item() == pytest.approx((1 - 4 * p / 3) * math.sin(theta), abs=1e-12)
    # amplitude damping: P1 -> (1 - g) P1, coherence -> sqrt(1 - g) coherence
    rho = rx_then(theta, 0.0, g)
    assert rho[1, 1].real.item() == pytest.approx((1 - g) * math.sin(theta / 2) ** 2, abs=1e-12)
    assert (2 * rho[0, 1].imag).item() == pytest.approx(math.sqrt(1 - g) * math.sin(theta), abs=1e-12)
    # trace preserved, Hermitian
    rho = rx_then(theta, p, g)
    assert torch.trace(rho).real.item() == pytest.approx(1.0, abs=1e-12)
    torch.testing.assert_close(rho, rho.conj().T)


def test_network_noise_after_every_gate() -> None:
    # 1 qubit, 1 block: RX(x) then U3(0,0,0) = I, each followed by the channels: two applications
    theta, p, g = 1.2, 0.05, 0.2
    for kw, expect in (
        ({"depolarizing": p}, (1 - 4 * p / 3) ** 2 * math.cos(theta)),
        ({"amplitude_damping": g}, 1 - 2 * (1 - g) ** 2 * math.sin(theta / 2) ** 2),
    ):
        net = QuantumActor(QNNConfig(qubits=1, layers=1, input_scale=1.0, precision="complex128", **kw), 1, 1)
        net.set_flat_parameters(torch.zeros(3))
        assert net.expectations(torch.tensor([[theta]])).item() == pytest.approx(expect, abs=1e-6)


def test_noisy_network_is_differentiable() -> None:
    torch.manual_seed(0)
    net = QuantumActor(QNNConfig(qubits=2, layers=1, depolarizing=0.02, amplitude_damping=0.05), 3, 2)
    net(torch.rand(4, 3)).sum().backward()
    assert torch.isfinite(net.weights.grad).all() and net.weights.grad.abs().max() > 0
