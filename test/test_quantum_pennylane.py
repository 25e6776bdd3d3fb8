"""The engine against an independent simulator: PennyLane default.qubit / default.mixed."""

from __future__ import annotations

import numpy as np
import pennylane as qml
import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.circuit import Ansatz


def pennylane_ops(ansatz: Ansatz, w: np.ndarray, angles: np.ndarray, noise: tuple[float, float] = (0, 0)):
    """Queue the network's circuit in PennyLane (angles (C, q) of one sample, or (B, C, q) broadcast)."""
    n = ansatz.qubits

    def after(wires) -> None:
        for wire in wires:
            if noise[0] > 0:
                qml.DepolarizingChannel(noise[0], wires=wire)
            if noise[1] > 0:
                qml.AmplitudeDamping(noise[1], wires=wire)

    enc = {"rx": qml.RX, "ry": qml.RY, "rz": qml.RZ}[ansatz.encoding]
    if ansatz.encoding == "rz":
        for j in range(n):
            qml.Hadamard(j)
            after([j])
    for k in range(ansatz.blocks):
        chunk = angles[..., k % ansatz.chunks, :]
        for j in range(n):
            enc(chunk[..., j], wires=j)
            after([j])
        for j in range(n):
            qml.U3(*w[k, j], wires=j)
            after([j])
        for i, (c, t) in enumerate(ansatz.pairs):
            if ansatz.entangler == "cu3":
                qml.ctrl(qml.U3(*w[k, n + i], wires=t), control=c)
            elif ansatz.entangler == "cnot":
                qml.CNOT([c, t])
            else:
                qml.CZ([c, t])
            after([c, t])
    return [qml.expval(qml.prod(*[qml.PauliZ(q) for q in obs])) for obs in ansatz.observables]


def pennylane_expvals(net, x: torch.Tensor, device: str = "default.qubit", noise=(0.0, 0.0)) -> np.ndarray:
    a = net.ansatz
    dev = qml.device(device, wires=a.qubits)
    w = net.weights.detach().double().numpy()
    angles = a.chunked_angles(x.double(), net.config.input_scale).numpy()

    @qml.qnode(dev)
    def circuit(ang):
        return pennylane_ops(a, w, ang, noise)

    if device == "default.qubit":
        out = np.asarray(circuit(angles))  # parameter broadcasting over the batch
        return out.T if out.ndim == 2 else out[None, :]
    return np.stack([np.asarray(circuit(angles[i])) for i in range(angles.shape[0])])


@pytest.mark.parametrize(
    ("cfg", "input_dim", "n_out"),
    [
        (dict(qubits=4, layers=3), 7, 5),  # the default actor
        (dict(qubits=3, layers=2, encoding="ry", entangler="cnot"), 8, 6),
        (dict(qubits=5, layers=1, encoding="rz", entangler="cz"), 12, 5),
        (dict(qubits=2, layers=4, input_scale=1.3), 3, 3),
    ],
)
def test_actor_matches_default_qubit(cfg, input_dim, n_out) -> None:
    torch.manual_seed(input_dim)
    net = QuantumActor(QNNConfig(**cfg, precision="complex128"), input_dim, n_out)
    x = torch.rand(6, input_dim) * 2 - 1
    ours = net.expectations(x).detach().double().numpy()
    np.testing.assert_allclose(ours, pennylane_expvals(net, x), atol=1e-6)


def test_critic_matches_default_qubit() -> None:
    torch.manual_seed(3)
    net = QuantumCritic(QNNConfig(qubits=4, layers=1, precision="complex128"), 40)
    x = torch.rand(5, 40)
    ours = net.expectations(x).detach().double().numpy()
    np.testing.assert_allclose(ours, pennylane_expvals(net, x), atol=1e-6)


def test_many_qubits_gate_by_gate_path_matches_default_qubit() -> None:
    torch.manual_seed(4)
    net = QuantumActor(QNNConfig(qubits=10, layers=1, precision="complex128"), 12, 12)
    assert net.fused is None  # above FUSED_MAX_QUBITS: simulated gate by gate
    x = torch.rand(3, 12)
    ours = net.expectations(x).detach().double().numpy()
    np.testing.assert_allclose(ours, pennylane_expvals(net, x), atol=1e-6)


@pytest.mark.parametrize("noise", [(0.05, 0.0), (0.0, 0.1), (0.03, 0.07)])
def test_noisy_network_matches_default_mixed(noise) -> None:
    torch.manual_seed(1)
    cfg = QNNConfig(
        qubits=3, layers=1, depolarizing=noise[0], amplitude_damping=noise[1], precision="complex128"
    )
    net = QuantumActor(cfg, 5, 4)
    x = torch.rand(3, 5) * 2 - 1
    ours = net.expectations(x).detach().double().numpy()
    ref = pennylane_expvals(net, x, "default.mixed", noise)
    np.testing.assert_allclose(ours, ref, atol=1e-6)
    clean = QuantumActor(QNNConfig(qubits=3, layers=1, precision="complex128"), 5, 4)
    clean.load_state_dict(net.state_dict())
    assert np.abs(ours - clean.expectations(x).detach().numpy()).max() > 1e-3  # the noise does act
