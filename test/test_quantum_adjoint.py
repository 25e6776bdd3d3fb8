"""The hand-written backward passes of the fused simulator (fused_adjoint.py) against plain autograd."""

from __future__ import annotations

import math

import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic, engine, gates
from qmacn_ros.quantum.circuit import ring_pairs
from qmacn_ros.quantum.fused import FusedCircuit
from qmacn_ros.quantum.fused_adjoint import propagate, ring_rows
from qmacn_ros.quantum.stacked import QuantumStack

TOL = {torch.complex64: 1e-4, torch.complex128: 1e-10}  # relative to the largest magnitude


def close(a: torch.Tensor, b: torch.Tensor, dtype: torch.dtype) -> None:
    scale = max(1.0, b.abs().max().item())
    assert (a - b).abs().max().item() <= TOL[dtype] * scale


def random_unitaries(shape: tuple[int, ...], d: int, dtype: torch.dtype) -> torch.Tensor:
    z = torch.randn(*shape, d, d, dtype=dtype)
    q, _ = torch.linalg.qr(z)
    return q


def plain_propagate(matrices: torch.Tensor, phases: torch.Tensor) -> torch.Tensor:
    """The loop of FusedCircuit.amplitudes on chunk-major phases (C, *P, B, d), by autograd."""
    chunks, d = phases.shape[0], phases.shape[-1]
    psi = (phases[0] / math.sqrt(d)) @ matrices[..., 0, :, :]
    for k in range(1, matrices.shape[-3]):
        psi = (psi * phases[k % chunks]) @ matrices[..., k, :, :]
    return psi


def unit_phases(shape: tuple[int, ...], dtype: torch.dtype) -> torch.Tensor:
    real = torch.float64 if dtype == torch.complex128 else torch.float32
    theta = torch.rand(shape, dtype=real) * 6 - 3
    return torch.complex(torch.cos(theta), torch.sin(theta))


def value_and_grads(fn, matrices, phases, weight):
    m = matrices.detach().clone().requires_grad_()
    p = phases.detach().clone().requires_grad_()
    psi = fn(m, p)
    loss = (engine.probabilities(psi) * weight).sum() + (psi.real * psi.imag).sum()
    loss.backward()
    return psi.detach(), m.grad, p.grad


@pytest.mark.parametrize("dtype", [torch.complex64, torch.complex128])
@pytest.mark.parametrize("lead,phase_lead", [((), ()), ((3,), ()), ((3,), (3,)), ((2, 3), (3,))])
def test_propagate_equals_autograd(dtype, lead, phase_lead) -> None:
    torch.manual_seed(0)
    k_blocks, chunks, b, d = 7, 3, 5, 8
    matrices = random_unitaries((*lead, k_blocks), d, dtype)
    phases = unit_phases((chunks, *phase_lead, b, d), dtype)
    weight = torch.rand(d, dtype=torch.float64 if dtype == torch.complex128 else torch.float32)
    new = value_and_grads(propagate, matrices, phases, weight)
    old = value_and_grads(plain_propagate, matrices, phases, weight)
    for a, ref in zip(new, old, strict=True):
        assert a.shape == ref.shape
        close(a, ref, dtype)


def test_propagate_gradcheck() -> None:
    torch.manual_seed(1)
    matrices = random_unitaries((2, 4), 4, torch.complex128).requires_grad_()
    phases = unit_phases((2, 2, 3, 4), torch.complex128).requires_grad_()
    assert torch.autograd.gradcheck(propagate, (matrices, phases))


def plain_ring(rows: torch.Tensor, targets: torch.Tensor, pairs, n: int) -> torch.Tensor:
    for i, pair in enumerate(pairs):
        rows = engine.apply_gate(rows, gates.controlled(targets[..., i, :, :]), pair, n)
    return rows


@pytest.mark.parametrize("dtype", [torch.complex64, torch.complex128])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_ring_rows_equals_autograd(dtype, n: int) -> None:
    torch.manual_seed(n)
    pairs = ring_pairs(n)
    d = 2**n
    rows = torch.randn(2, 5, d, d, dtype=dtype)
    targets = random_unitaries((2, 5, len(pairs)), 2, dtype)
    out = {}
    for name, fn in (("new", ring_rows), ("old", plain_ring)):
        r = rows.clone().requires_grad_()
        t = targets.clone().requires_grad_()
        y = fn(r, t, pairs, n)
        (y.real.square() * torch.arange(d) + y.imag).sum().backward()
        out[name] = (y.detach(), r.grad, t.grad)
    for a, ref in zip(out["new"], out["old"], strict=True):
        close(a, ref, dtype)


def test_ring_rows_gradcheck() -> None:
    torch.manual_seed(2)
    rows = torch.randn(2, 8, 8, dtype=torch.complex128).requires_grad_()
    targets = torch.randn(2, 3, 2, 2, dtype=torch.complex128).requires_grad_()
    assert torch.autograd.gradcheck(lambda r, t: ring_rows(r, t, ring_pairs(3), 3), (rows, targets))


def network_grads(net, x: torch.Tensor, adjoint: bool):
    net.fused = FusedCircuit(net.ansatz, net.complex_dtype, adjoint=adjoint)
    net.zero_grad()
    x = x.clone().requires_grad_()
    out = net(x)
    ((out - 0.3) ** 2).sum().backward()
    return out.detach(), net.weights.grad.clone(), x.grad


CONFIGS = [
    dict(qubits=4, layers=1, entangler="cu3", encoding="rx", input_scale=0.1),  # the default critic
    dict(qubits=3, layers=2, entangler="cu3", encoding="ry"),
    dict(qubits=4, layers=2, entangler="cnot", encoding="rz"),
    dict(qubits=2, layers=3, entangler="cz", encoding="rx"),
]


@pytest.mark.parametrize("precision", ["complex64", "complex128"])
@pytest.mark.parametrize("cfg", CONFIGS)
def test_networks_equal_plain_autograd(precision: str, cfg: dict) -> None:
    torch.manual_seed(3)
    config = QNNConfig(**cfg, precision=precision, kernel="torch")  # the fused engine's two paths
    dtype = torch.complex128 if precision == "complex128" else torch.complex64
    for net, width in ((QuantumCritic(config, 22), 22), (QuantumActor(config, 7, 2), 7)):
        x = torch.rand(9, width) * 2 - 1
        new = network_grads(net, x, adjoint=True)
        old = network_grads(net, x, adjoint=False)
        for a, ref in zip(new, old, strict=True):
            close(a, ref, dtype)


@pytest.mark.parametrize("precision", ["complex64", "complex128"])
def test_stack_equals_plain_autograd(precision: str) -> None:
    torch.manual_seed(4)
    config = QNNConfig(qubits=4, layers=1, entangler="cu3", input_scale=0.1, precision=precision,
                       kernel="torch")
    dtype = torch.complex128 if precision == "complex128" else torch.complex64
    nets = [QuantumCritic(config, 40) for _ in range(3)]
    x = torch.rand(3, 6, 40) * 2 - 1
    out = {}
    for adjoint in (True, False):
        nets[0].fused = FusedCircuit(nets[0].ansatz, nets[0].complex_dtype, adjoint=adjoint)
        stack = QuantumStack(nets)
        for n in nets:
            n.zero_grad()
        v = stack(x)
        (v**2).sum().backward()
        out[adjoint] = (v.detach(), torch.stack([n.weights.grad for n in nets]))
    for a, ref in zip(out[True], out[False], strict=True):
        close(a, ref, dtype)
