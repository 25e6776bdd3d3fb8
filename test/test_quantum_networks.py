"""QuantumActor / QuantumCritic: interface, parameter vectors, bad inputs, fused vs gate-by-gate."""

from __future__ import annotations

import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.circuit import Ansatz, reference_probabilities
from qmacn_ros.quantum.fused import FusedCircuit
from qmacn_ros.schema import ConfigError, build


@pytest.fixture(autouse=True)
def _seed() -> None:
    torch.manual_seed(0)


def test_shapes_parameter_counts_and_architecture() -> None:
    actor = QuantumActor(QNNConfig(qubits=4, layers=3), 7, 5)
    assert actor(torch.rand(6, 7)).shape == (6, 5)
    assert actor(torch.rand(7)).shape == (5,)
    # 2 chunks x 3 layers = 6 blocks of (4 U3 + 4 CU3) x 3 angles
    assert actor.num_parameters() == 6 * 8 * 3 == 144
    assert actor.architecture() == "quantum-actor:qubits=4,layers=3,in=7,out=5,encoding=rx,entangler=cu3"
    assert actor.observable_names() == ["Z0", "Z1", "Z2", "Z3", "Z0Z1"]
    critic = QuantumCritic(QNNConfig(qubits=4, layers=1, beta=10.0), 200)
    v = critic(torch.rand(3, 200))
    assert v.shape == (3,)
    assert critic.num_parameters() == 50 * 8 * 3 == 1200
    assert torch.all(v.abs() <= 10.0 + 1e-5)
    cnot = QuantumCritic(QNNConfig(qubits=3, layers=2, entangler="cnot"), 7)
    assert cnot.num_parameters() == 2 * 3 * 3 * 3  # U3 only
    assert list(actor.state_dict()) == ["weights"]


def test_logits_are_beta_times_expectations() -> None:
    actor = QuantumActor(QNNConfig(beta=2.5), 7, 5)
    x = torch.rand(4, 7) * 2 - 1
    torch.testing.assert_close(actor(x), 2.5 * actor.expectations(x))
    assert torch.all(actor.expectations(x).abs() <= 1.0 + 1e-6)


def test_flat_parameters_roundtrip_and_cache_invalidation() -> None:
    a = QuantumActor(QNNConfig(), 7, 5)
    b = QuantumActor(QNNConfig(), 7, 5)
    x = torch.rand(5, 7)
    with torch.no_grad():
        before = b(x)  # fills b's matrix cache
    v = a.get_flat_parameters()
    assert v.dtype == torch.float32 and v.shape == (a.num_parameters(),)
    b.set_flat_parameters(v)
    torch.testing.assert_close(b.get_flat_parameters(), v)
    with torch.no_grad():
        after = b(x)
    assert not torch.allclose(before, after)
    torch.testing.assert_close(after, a(x).detach())
    # an optimizer step (in place) also invalidates the cache
    opt = torch.optim.SGD(b.parameters(), lr=0.5)
    b(x).sum().backward()
    opt.step()
    with torch.no_grad():
        cached = b(x)
    torch.testing.assert_close(cached, b(x).detach())
    assert not torch.allclose(cached, after)
    # a differentiable forward leaves its matrices for no-grad calls with the same weights
    y = torch.rand(3, 7)
    b(x)
    with torch.no_grad():
        reused = b(y)
    fresh = QuantumActor(QNNConfig(), 7, 5)
    fresh.load_state_dict(b.state_dict())
    torch.testing.assert_close(reused, fresh(y).detach())
    # and load_state_dict invalidates the cache too
    b.load_state_dict(a.state_dict())
    with torch.no_grad():
        torch.testing.assert_close(b(x), after)


def test_bad_inputs_raise_clear_errors() -> None:
    actor = QuantumActor(QNNConfig(), 7, 5)
    with pytest.raises(ValueError, match=r"shape \(B, 7\)"):
        actor(torch.rand(2, 6))
    bad = torch.rand(2, 7)
    bad[1, 3] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        actor(bad)
    with pytest.raises(ValueError, match="length 144"):
        actor.set_flat_parameters(torch.zeros(143))
    with pytest.raises(ValueError, match="NaN"):
        actor.set_flat_parameters(torch.full((144,), float("nan")))
    with pytest.raises(ValueError, match="observables"):
        QuantumActor(QNNConfig(qubits=2), 7, 5)  # only Z0, Z1, Z0Z1 exist on 2 qubits
    with pytest.raises(ValueError, match="input_dim"):
        QuantumCritic(QNNConfig(), 0)
    with pytest.raises(TypeError, match="QNNConfig"):
        QuantumCritic({"qubits": 4}, 3)  # type: ignore[arg-type]


def test_config_validation_names_the_key() -> None:
    with pytest.raises(ConfigError, match=r"actor\.qubits: must be <= 12"):
        build(QNNConfig, {"qubits": 13}, "actor")
    with pytest.raises(ConfigError, match=r"critic\.gradient: must be one of"):
        build(QNNConfig, {"gradient": "adjoint"}, "critic")
    with pytest.raises(ConfigError, match=r"actor\.qubits: noise uses a density matrix"):
        build(QNNConfig, {"qubits": 9, "depolarizing": 0.01}, "actor")
    with pytest.raises(ConfigError, match=r"actor\.beta: must be > 0"):
        build(QNNConfig, {"beta": 0}, "actor")


@pytest.mark.parametrize("encoding", ["rx", "ry", "rz"])
@pytest.mark.parametrize("entangler", ["cu3", "cnot", "cz"])
def test_fused_equals_gate_by_gate(encoding: str, entangler: str) -> None:
    cfg = QNNConfig(qubits=3, layers=2, encoding=encoding, entangler=entangler)
    ansatz = Ansatz.from_config(cfg, 8, 4)
    w = torch.rand(ansatz.weight_shape, dtype=torch.float64) * 6 - 3
    angles = ansatz.chunked_angles(torch.rand(5, 8, dtype=torch.float64) * 2 - 1, cfg.input_scale)
    fused = FusedCircuit(ansatz, torch.complex128).probabilities(w, angles)
    ref = reference_probabilities(ansatz, w, angles, torch.complex128)
    torch.testing.assert_close(fused, ref, atol=1e-12, rtol=0)
    torch.testing.assert_close(fused.sum(-1), torch.ones(5, dtype=torch.float64))


def test_batched_equals_one_by_one() -> None:
    critic = QuantumCritic(QNNConfig(qubits=3, layers=2, precision="complex128"), 11)
    x = torch.rand(9, 11)
    batched = critic(x)
    for i in range(9):
        torch.testing.assert_close(critic(x[i : i + 1])[0], batched[i], atol=1e-6, rtol=0)


@pytest.mark.parametrize("make", [lambda c: QuantumActor(c, 7, 5), lambda c: QuantumCritic(c, 200)])
def test_complex64_error_is_small(make) -> None:
    lo = make(QNNConfig(qubits=4, layers=3 if make(QNNConfig()).kind == "actor" else 1))
    hi_cfg = QNNConfig(qubits=4, layers=lo.ansatz.layers, precision="complex128")
    hi = make(hi_cfg)
    hi.load_state_dict(lo.state_dict())
    x = torch.rand(64, lo.input_dim) * 2 - 1
    err = (lo.expectations(x).double() - hi.expectations(x).double()).abs().max().item()
    assert err < 5e-5  # docs/quantum.md: complex64 error of the expectations (measured <= 2e-5)
    assert hi.expectations(x).dtype == torch.float32
