"""Statevector/density-matrix engine against hand-derived values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from qmacn_ros.quantum import engine, gates

C = torch.complex128


def t(v: float) -> torch.Tensor:
    return torch.tensor(v, dtype=torch.float64)


def run(n: int, ops: list[tuple[torch.Tensor, tuple[int, ...]]], lead: tuple[int, ...] = ()) -> torch.Tensor:
    state = engine.zero_state(lead, n, C)
    for mat, wires in ops:
        state = engine.apply_gate(state, mat, wires, n)
    return state


@pytest.mark.parametrize("theta", [0.0, 0.3, 1.7, -2.9])
def test_single_qubit_rotations_expectations(theta: float) -> None:
    # RX(t)|0> = cos(t/2)|0> - i sin(t/2)|1>: <Z> = cos t; RY likewise; RZ leaves |0> with <Z> = 1
    for gate, expect in ((gates.rx, math.cos(theta)), (gates.ry, math.cos(theta)), (gates.rz, 1.0)):
        s = run(1, [(gate(t(theta)), (0,))])
        assert engine.expval_z(s, [(0,)], 1).item() == pytest.approx(expect, abs=1e-12)
    s = run(1, [(gates.rx(t(theta)), (0,))])
    assert s[1].item() == pytest.approx(complex(0, -math.sin(theta / 2)), abs=1e-12)
    s = run(1, [(gates.ry(t(theta)), (0,))])
    assert s[1].item() == pytest.approx(math.sin(theta / 2), abs=1e-12)


def test_u3_matrix_and_decomposition() -> None:
    th, ph, la = 0.7, -1.1, 2.3
    u = gates.u3(t(th), t(ph), t(la)).numpy()
    expect = np.array(
        [
            [math.cos(th / 2), -np.exp(1j * la) * math.sin(th / 2)],
            [np.exp(1j * ph) * math.sin(th / 2), np.exp(1j * (ph + la)) * math.cos(th / 2)],
        ]
    )
    np.testing.assert_allclose(u, expect, atol=1e-12)
    p = lambda a: np.diag([1, np.exp(1j * a)])  # noqa: E731
    np.testing.assert_allclose(u, p(ph) @ gates.ry(t(th)).numpy() @ p(la), atol=1e-12)
    np.testing.assert_allclose(u @ u.conj().T, np.eye(2), atol=1e-12)


def test_bell_state() -> None:
    h = torch.tensor(gates.HADAMARD, dtype=C)
    s = run(2, [(h, (0,)), (gates.cnot(C), (0, 1))])
    np.testing.assert_allclose(s.numpy(), [2**-0.5, 0, 0, 2**-0.5], atol=1e-12)
    assert engine.expval_z(s, [(0, 1)], 2).item() == pytest.approx(1.0)
    assert engine.expval_z(s, [(0,)], 2).item() == pytest.approx(0.0, abs=1e-12)
    # with control and target swapped on the reversed wire order: same state
    s2 = run(2, [(h, (1,)), (gates.cnot(C), (1, 0))])
    np.testing.assert_allclose(s2.numpy(), s.numpy(), atol=1e-12)


def test_qubit_zero_is_most_significant_bit() -> None:
    x = gates.rx(t(math.pi))
    s = run(3, [(x, (0,))])  # |100> = index 4
    assert abs(s[4].item()) == pytest.approx(1.0)
    assert engine.z_signs(3)[:, 4].tolist() == [-1.0, 1.0, 1.0]


def test_cu3_equals_its_matrix_on_every_wire_pair() -> None:
    th, ph, la = 1.3, 0.4, -2.2
    u = gates.u3(t(th), t(ph), t(la)).numpy()
    full = np.zeros((4, 4), complex)
    full[:2, :2] = np.eye(2)
    full[2:, 2:] = u
    np.testing.assert_allclose(gates.cu3(t(th), t(ph), t(la)).numpy(), full, atol=1e-12)
    # embedded in 3 qubits: columns of the simulated map = kron structure built by numpy
    n = 3
    for c, tgt in ((0, 1), (2, 0), (1, 2), (2, 1)):
        eye = torch.eye(8, dtype=C)
        cols = engine.apply_gate(eye, gates.cu3(t(th), t(ph), t(la)), (c, tgt), n).numpy().T
        expect = np.zeros((8, 8), complex)
        for b in range(8):
            bits = [(b >> (n - 1 - q)) & 1 for q in range(n)]
            if bits[c] == 0:
                expect[b, b] = 1
                continue
            for out_t in (0, 1):
                nb = list(bits)
                nb[tgt] = out_t
                idx = sum(v << (n - 1 - q) for q, v in enumerate(nb))
                expect[idx, b] = u[out_t, bits[tgt]]
        np.testing.assert_allclose(cols, expect, atol=1e-12)


@pytest.mark.parametrize("make", [gates.crx, gates.cry, gates.crz])
def test_controlled_rotations_on_control_zero_and_one(make) -> None:
    theta = t(0.9)
    single = {gates.crx: gates.rx, gates.cry: gates.ry, gates.crz: gates.rz}[make](theta)
    h = torch.tensor(gates.HADAMARD, dtype=C)
    # control |0>: target untouched (|0> then H on target to make RZ visible in amplitudes)
    s0 = run(2, [(h, (1,)), (make(theta), (0, 1))])
    np.testing.assert_allclose(s0.numpy(), [2**-0.5, 2**-0.5, 0, 0], atol=1e-12)
    # control |1>: target gets the rotation
    x = gates.rx(t(math.pi))
    s1 = run(2, [(x, (0,)), (h, (1,)), (make(theta), (0, 1))])
    tgt = single.numpy() @ (np.array([1, 1]) / 2**0.5)
    np.testing.assert_allclose(s1.numpy()[2:], -1j * tgt, atol=1e-12)
    np.testing.assert_allclose(s1.numpy()[:2], [0, 0], atol=1e-12)


def test_cz_phase_and_norm_preservation() -> None:
    h = torch.tensor(gates.HADAMARD, dtype=C)
    s = run(2, [(h, (0,)), (h, (1,)), (gates.cz(C), (0, 1))])
    np.testing.assert_allclose(s.numpy(), [0.5, 0.5, 0.5, -0.5], atol=1e-12)
    g = torch.Generator().manual_seed(1)
    ops = []
    for _ in range(20):
        a = torch.rand(3, generator=g, dtype=torch.float64) * 6
        ops.append((gates.u3(a[0], a[1], a[2]), (int(torch.randint(0, 4, (1,), generator=g)),)))
        ops.append((gates.cu3(a[1], a[2], a[0]), (0, 3)))
    s = run(4, ops)
    assert torch.linalg.vector_norm(s).item() == pytest.approx(1.0, abs=1e-12)


def test_batched_per_sample_angles_equal_one_by_one() -> None:
    angles = torch.linspace(-3, 3, 7, dtype=torch.float64)
    shared = gates.u3(t(0.3), t(1.2), t(-0.5))
    batched = run(3, [(gates.ry(angles), (1,)), (shared, (0,)), (gates.crx(angles), (1, 2))], lead=(7,))
    for i, a in enumerate(angles):
        one = run(3, [(gates.ry(a), (1,)), (shared, (0,)), (gates.crx(a), (1, 2))])
        np.testing.assert_allclose(batched[i].numpy(), one.numpy(), atol=1e-12)


def test_density_matrix_gate_matches_statevector() -> None:
    g = gates.u3(t(0.4), t(1.0), t(2.0))
    s = run(2, [(g, (1,)), (gates.cu3(t(1.0), t(0.5), t(0.1)), (1, 0))])
    rho = torch.zeros(4, 4, dtype=C)
    rho[0, 0] = 1
    rho = engine.apply_gate_dm(rho, g, (1,), 2)
    rho = engine.apply_gate_dm(rho, gates.cu3(t(1.0), t(0.5), t(0.1)), (1, 0), 2)
    np.testing.assert_allclose(rho.numpy(), np.outer(s.numpy(), s.numpy().conj()), atol=1e-12)
