"""Autograd vs parameter-shift (Eq. param-shift, four-term rule for CU3) vs finite differences."""

from __future__ import annotations

import math

import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic, gates
from qmacn_ros.quantum.param_shift import FOUR_TERM, TWO_TERM


def grads(net, x: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    net.zero_grad()
    loss = ((net(x) - target) ** 2).sum()  # an ordinary loss.backward()
    loss.backward()
    return net.weights.grad.detach().clone()


def pair(make, **cfg):
    auto = make(QNNConfig(**cfg, precision="complex128"))
    shift = make(QNNConfig(**cfg, precision="complex128", gradient="parameter_shift"))
    shift.load_state_dict(auto.state_dict())
    return auto, shift


@pytest.mark.parametrize(
    "cfg",
    [
        dict(qubits=4, layers=3),  # default actor shape (CU3 ring)
        dict(qubits=3, layers=2, encoding="ry", entangler="cnot"),
        dict(qubits=2, layers=2, encoding="rz", entangler="cz"),
    ],
)
def test_actor_parameter_shift_equals_autograd(cfg) -> None:
    torch.manual_seed(7)
    auto, shift = pair(lambda c: QuantumActor(c, 7, 3), **cfg)
    x = torch.rand(8, 7) * 2 - 1
    target = torch.randn(8, 3)
    torch.testing.assert_close(grads(shift, x, target), grads(auto, x, target), atol=1e-5, rtol=0)


def test_critic_parameter_shift_equals_autograd() -> None:
    torch.manual_seed(8)
    auto, shift = pair(lambda c: QuantumCritic(c, 13), qubits=3, layers=2)
    x = torch.rand(5, 13)
    target = torch.randn(5)
    g = grads(auto, x, target)
    assert g.abs().max() > 1e-2
    torch.testing.assert_close(grads(shift, x, target), g, atol=1e-5, rtol=0)


def test_gate_by_gate_parameter_shift_equals_autograd() -> None:
    torch.manual_seed(12)
    auto, shift = pair(lambda c: QuantumCritic(c, 9), qubits=9, layers=1)
    assert shift.fused is None
    x = torch.rand(2, 9)
    target = torch.randn(2)
    torch.testing.assert_close(grads(shift, x, target), grads(auto, x, target), atol=1e-5, rtol=0)


def test_noisy_parameter_shift_equals_autograd() -> None:
    torch.manual_seed(11)
    auto, shift = pair(lambda c: QuantumActor(c, 5, 3), qubits=2, layers=2, depolarizing=0.03,
                       amplitude_damping=0.05)
    x = torch.rand(3, 5)
    target = torch.randn(3, 3)
    torch.testing.assert_close(grads(shift, x, target), grads(auto, x, target), atol=1e-5, rtol=0)


@pytest.mark.parametrize("encoding", ["rx", "rz"])
def test_fused_gradients_match_gate_by_gate_autograd(encoding: str) -> None:
    # autograd through the fused simulator (phases and block matrices), w.r.t. weights and inputs
    from qmacn_ros.quantum.circuit import reference_probabilities

    torch.manual_seed(13)
    net = QuantumActor(QNNConfig(qubits=3, layers=2, encoding=encoding, precision="complex128"), 7, 4)
    x = (torch.rand(5, 7, dtype=torch.float64) * 2 - 1).requires_grad_()
    upstream = torch.randn(5, 4)
    (net.expectations(x) * upstream).sum().backward()
    gw, gx = net.weights.grad.clone(), x.grad.clone()
    net.zero_grad()
    x.grad = None
    angles = net.ansatz.chunked_angles(x, net.config.input_scale)
    ref = reference_probabilities(net.ansatz, net.weights, angles, torch.complex128) @ net.table
    (ref.float() * upstream).sum().backward()
    torch.testing.assert_close(gw, net.weights.grad, atol=1e-6, rtol=0)
    torch.testing.assert_close(gx, x.grad, atol=1e-6, rtol=0)
    assert gx.abs().max() > 1e-2


def test_autograd_matches_finite_differences() -> None:
    torch.manual_seed(9)
    net = QuantumActor(QNNConfig(qubits=3, layers=1, precision="complex128"), 4, 2)
    x = torch.rand(3, 4)

    def f(v: torch.Tensor) -> float:
        with torch.no_grad():
            net.set_flat_parameters(v)
            return float(net.expectations(x).double().sum())

    v0 = net.get_flat_parameters()
    net.zero_grad()
    net.expectations(x).sum().backward()
    g = net.weights.grad.reshape(-1).double()
    h = 1e-2
    for i in range(0, v0.numel(), 5):
        e = torch.zeros_like(v0)
        e[i] = h
        fd = (f(v0 + e) - f(v0 - e)) / (2 * h)  # O(h^2) error ~ 1e-5 for these smooth trig sums
        assert fd == pytest.approx(g[i].item(), abs=2e-4)


@pytest.mark.parametrize("theta", [0.2, 1.4, -2.6])
def test_four_term_rule_exact_for_controlled_ry(theta: float) -> None:
    # f(t) = <Z_0> + <Z_1> after H(0), RY(0.8)(1), CRY(t)(0->1), H(0):
    # <Z_0> = Re<phi|RY(t)|phi> = cos(t/2), <Z_1> = (cos(0.8) + cos(0.8 + t)) / 2: frequencies 1/2 and 1
    from qmacn_ros.quantum import engine

    h = torch.tensor(gates.HADAMARD, dtype=torch.complex128)

    def f(t: float) -> float:
        s = engine.zero_state((), 2, torch.complex128)
        s = engine.apply_gate(s, h, (0,), 2)
        s = engine.apply_gate(s, gates.ry(torch.tensor(0.8, dtype=torch.float64)), (1,), 2)
        s = engine.apply_gate(s, gates.cry(torch.tensor(t, dtype=torch.float64)), (0, 1), 2)
        s = engine.apply_gate(s, h, (0,), 2)
        return engine.expval_z(s, [(0,), (1,)], 2).sum().item()

    exact = -0.5 * math.sin(theta / 2) - 0.5 * math.sin(0.8 + theta)
    four = sum(c * f(theta + s) for s, c in FOUR_TERM)
    two = sum(c * f(theta + s) for s, c in TWO_TERM)
    assert four == pytest.approx(exact, abs=1e-12)
    assert abs(two - exact) > 1e-2  # the two-term rule is not exact for a controlled rotation


def test_parameter_shift_with_shots_is_unbiased_on_average() -> None:
    torch.manual_seed(10)
    auto, _ = pair(lambda c: QuantumActor(c, 3, 2), qubits=2, layers=1)
    shots = QuantumActor(QNNConfig(qubits=2, layers=1, gradient="parameter_shift", shots=4000), 3, 2)
    shots.load_state_dict(auto.state_dict())
    x = torch.rand(2, 3)
    auto.zero_grad()
    auto.expectations(x).sum().backward()
    exact = auto.weights.grad.clone()
    runs = []
    for _ in range(8):
        shots.zero_grad()
        shots.expectations(x).sum().backward()
        runs.append(shots.weights.grad.clone())
    mean = torch.stack(runs).mean(0)
    # per entry: <= 2*2 terms of var <= 1/4000 each, times 2 samples x 2 observables; 8 runs
    assert (mean - exact).abs().max().item() < 0.06
    assert torch.stack(runs).std(0).max().item() > 1e-4  # the estimates are random
