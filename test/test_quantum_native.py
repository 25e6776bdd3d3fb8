"""The native kernel (quantum/native) against the torch engines, its gradients, and its fallbacks."""

from __future__ import annotations

import copy
import warnings

import pytest
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.circuit import Ansatz, default_observables, reference_probabilities
from qmacn_ros.quantum.fused import FusedCircuit
from qmacn_ros.quantum.native import build, resolve_kernel
from qmacn_ros.quantum.native.circuit import NativeCircuit, _Kernel
from qmacn_ros.quantum.stacked import QuantumStack
from qmacn_ros.schema import ConfigError

pytestmark = pytest.mark.skipif(build.load() is None,
                                reason=f"no native kernel: {build.unavailable_reason()}")

SHAPES = [  # (qubits, layers, input_dim, encoding, entangler)
    (4, 1, 200, "rx", "cu3"),  # the default critic: 50 blocks
    (4, 3, 7, "rx", "cu3"),  # the default actor: a zero-padded chunk
    (3, 2, 5, "ry", "cnot"),
    (2, 2, 3, "rz", "cz"),
    (1, 3, 2, "ry", "cu3"),  # no ring
    (5, 1, 11, "rz", "cu3"),
    (8, 1, 9, "rx", "cu3"),  # the kernel's qubit limit: 256 amplitudes, a second partial chunk
]


def _ansatz(q: int, layers: int, width: int, enc: str, ent: str) -> Ansatz:
    return Ansatz(q, layers, width, enc, ent, default_observables(q, 1))


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("samples", [1, 21, 32])  # a part-filled tile, several tiles
@pytest.mark.parametrize("angle_grad", [True, False])  # False: the kernel skips the input gradient
def test_values_and_gradients_equal_the_fused_engine(shape, samples, angle_grad):
    """Probabilities and their gradients (weights, encoding angles) of a 3-network stack, complex128."""
    torch.manual_seed(0)
    a = _ansatz(*shape)
    fused, native = FusedCircuit(a, torch.complex128, adjoint=False), NativeCircuit(a, torch.complex128)
    w = torch.empty(3, *a.weight_shape, dtype=torch.float64).uniform_(-3, 3).requires_grad_()
    x = torch.rand(3, samples, a.input_dim, dtype=torch.float64) * 2 - 1
    angles = torch.stack([a.chunked_angles(x[s], 1.3) for s in range(3)]).requires_grad_(angle_grad)
    p_fused, p_native = fused.probabilities(w, angles), native.probabilities(w, angles)
    torch.testing.assert_close(p_native, p_fused, rtol=0, atol=1e-12)
    weight = torch.randn_like(p_fused)
    wrt = (w, angles) if angle_grad else (w,)
    g_fused = torch.autograd.grad((p_fused * weight).sum(), wrt)
    g_native = torch.autograd.grad((p_native * weight).sum(), wrt)
    for got, want in zip(g_native, g_fused, strict=True):
        torch.testing.assert_close(got, want, rtol=0, atol=1e-11)


@pytest.mark.parametrize("shape", SHAPES[1:4])
def test_values_equal_the_gate_by_gate_reference(shape):
    torch.manual_seed(1)
    a = _ansatz(*shape)
    w = torch.empty(a.weight_shape, dtype=torch.float64).uniform_(-3, 3)
    angles = a.chunked_angles(torch.rand(9, a.input_dim, dtype=torch.float64), 2.0)
    ref = reference_probabilities(a, w, angles, torch.complex128)
    got = NativeCircuit(a, torch.complex128).probabilities(w, angles)
    torch.testing.assert_close(got, ref, rtol=0, atol=1e-12)


def test_complex64_is_within_float32_error_of_complex128():
    torch.manual_seed(2)
    a = _ansatz(*SHAPES[0])
    w = torch.empty(a.weight_shape, dtype=torch.float64).uniform_(-3, 3)
    angles = a.chunked_angles(torch.rand(40, a.input_dim, dtype=torch.float64), 0.1)
    exact = NativeCircuit(a, torch.complex128).probabilities(w, angles)
    single = NativeCircuit(a, torch.complex64).probabilities(w.float(), angles.float())
    assert single.dtype == torch.float32
    err = (single.double() - exact).abs().max().item()
    assert 0 < err < 2e-5  # the fused engine's measured complex64 error at 50 blocks: <= 1.5e-5


def test_kernel_gradcheck():
    """The kernel op's backward against finite differences of its forward (all four inputs)."""
    torch.manual_seed(3)
    a = _ansatz(3, 2, 5, "rx", "cu3")
    native = NativeCircuit(a, torch.complex128)
    half = torch.rand(2, 3, a.chunks, a.qubits, dtype=torch.float64)
    cs, sn = torch.cos(half).requires_grad_(), torch.sin(half).requires_grad_()
    u, ring = native.prepare(torch.rand(2, *a.weight_shape, dtype=torch.float64) * 6 - 3)
    u, ring = u.detach().requires_grad_(), ring.detach().requires_grad_()
    assert torch.autograd.gradcheck(lambda c, s, uu, rr: _Kernel.apply(c, s, uu, rr, native._spec),
                                    (cs, sn, u, ring))


def test_a_network_in_a_stack_equals_the_network_alone():
    """Each run's samples fill their own tiles, so the kernel computes them alike in a stack and alone;
    the torch ops around it (cos/sin, the readout product) may round differently for another batch
    shape, so values agree to float32 rounding and gradients to float32 rounding of their scale."""
    torch.manual_seed(4)
    config = QNNConfig(qubits=4, layers=1, input_scale=0.1, beta=10.0, kernel="native")
    nets = [QuantumCritic(config, 40) for _ in range(3)]
    x = torch.rand(3, 21, 40)
    stacked = QuantumStack(nets)(x)
    stacked.pow(2).sum().backward()
    grads = [n.weights.grad.clone() for n in nets]
    for s, net in enumerate(nets):
        net.zero_grad()
        alone = net(x[s])
        alone.pow(2).sum().backward()
        torch.testing.assert_close(alone.detach(), stacked[s].detach(), rtol=1e-6, atol=1e-6)
        scale = grads[s].abs().max().item()
        torch.testing.assert_close(net.weights.grad, grads[s], rtol=0, atol=1e-6 * scale)


def test_networks_use_the_kernel_their_config_names():
    assert QuantumActor(QNNConfig(kernel="native"), 7, 5).native is not None
    torch_actor = QuantumActor(QNNConfig(kernel="torch"), 7, 5)
    assert torch_actor.native is None and torch_actor.simulator is torch_actor.fused
    assert QuantumActor(QNNConfig(qubits=2, depolarizing=0.1), 3, 2).native is None  # noise: density matrix
    torch.manual_seed(5)
    nat = QuantumActor(QNNConfig(kernel="native", precision="complex128"), 7, 5)
    ref = QuantumActor(QNNConfig(kernel="torch", precision="complex128"), 7, 5)
    ref.load_state_dict(nat.state_dict())
    x = torch.rand(6, 7)
    torch.testing.assert_close(nat(x), ref(x), rtol=0, atol=1e-6)


def test_cached_gates_follow_weight_changes():
    torch.manual_seed(6)
    actor = QuantumActor(QNNConfig(kernel="native"), 7, 5)
    x = torch.rand(4, 7)
    with torch.no_grad():
        before = actor(x)
    actor.set_flat_parameters(torch.rand(actor.num_parameters()))
    with torch.no_grad():
        after = actor(x)
    fresh = QuantumActor(QNNConfig(kernel="native"), 7, 5)
    fresh.load_state_dict(actor.state_dict())
    with torch.no_grad():
        assert not torch.allclose(before, after)
        assert torch.equal(after, fresh(x))


def test_without_a_compiler_auto_falls_back_and_native_is_an_error(monkeypatch, tmp_path):
    with monkeypatch.context() as patch:
        patch.setenv("CC", str(tmp_path / "no-such-compiler"))
        patch.setenv("QMACN_KERNEL_CACHE", str(tmp_path / "cache"))
        build.load.cache_clear()
        try:
            assert build.load() is None and "no C compiler" in build.unavailable_reason()
            with pytest.raises(ConfigError, match="kernel"):
                QuantumActor(QNNConfig(kernel="native"), 7, 5)
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always")
                actor = QuantumActor(QNNConfig(), 7, 5)
            assert actor.native is None and actor.simulator is actor.fused
            assert resolve_kernel(QNNConfig()).kernel == "torch"
        finally:
            build.load.cache_clear()
    assert resolve_kernel(QNNConfig()).kernel == "native" and build.unavailable_reason() is None


def test_a_failing_build_reports_the_compiler_error(monkeypatch, tmp_path):
    compiler = tmp_path / "cc"
    compiler.write_text("#!/bin/sh\necho 'broken toolchain' >&2\nexit 1\n")
    compiler.chmod(0o755)
    with monkeypatch.context() as patch:
        patch.setenv("CC", str(compiler))
        patch.setenv("QMACN_KERNEL_CACHE", str(tmp_path / "cache"))
        build.load.cache_clear()
        try:
            assert build.load() is None
            assert "broken toolchain" in build.unavailable_reason()
            assert not list((tmp_path / "cache").glob("*"))  # no half-written library left behind
        finally:
            build.load.cache_clear()


def test_the_kernel_config_key_is_validated():
    from qmacn_ros.interface.profile import project_config

    assert project_config({"critic": {"kernel": "torch"}}).critic.kernel == "torch"
    with pytest.raises(ConfigError, match=r"critic\.kernel"):
        project_config({"critic": {"kernel": "cuda"}})


def test_networks_deep_copy_and_a_target_critic_trains():
    """A native network deep-copies (CTDELearner's target critic) and the copy computes the same."""
    from qmacn_ros.learning.config import TrainingConfig
    from qmacn_ros.learning.ctde import CTDELearner

    torch.manual_seed(7)
    critic = QuantumCritic(QNNConfig(qubits=4, layers=1, input_scale=0.1, beta=10.0, kernel="native"), 24)
    twin = copy.deepcopy(critic)
    x = torch.rand(5, 24)
    assert twin.native is not None and torch.equal(twin(x), critic(x))
    learner = CTDELearner([QuantumActor(QNNConfig(kernel="native"), 7, 5)], critic,
                          TrainingConfig(target_network=True, reward_scale=1.0))
    assert learner.target_critic is not None and learner.target_critic.native is not None


def test_an_empty_batch_gives_empty_outputs():
    actor = QuantumActor(QNNConfig(kernel="native"), 7, 5)
    assert actor(torch.zeros(0, 7)).shape == (0, 5)
    out = actor(torch.zeros(0, 7).requires_grad_())
    out.sum().backward()
    assert actor.weights.grad is not None and not actor.weights.grad.any()


def test_native_refuses_what_it_cannot_simulate_and_auto_records_torch_there():
    with pytest.raises(ConfigError, match="kernel"):
        QNNConfig(kernel="native", depolarizing=0.1, qubits=2)
    with pytest.raises(ConfigError, match="kernel"):
        QNNConfig(kernel="native", qubits=9)
    assert resolve_kernel(QNNConfig(qubits=2, depolarizing=0.1)).kernel == "torch"
    assert resolve_kernel(QNNConfig(qubits=9)).kernel == "torch"


def test_the_kernel_op_refuses_inputs_of_another_shape():
    a = _ansatz(3, 2, 5, "rx", "cu3")
    native = NativeCircuit(a, torch.complex64)
    u, ring = native.prepare(torch.zeros(1, *a.weight_shape))
    angles = torch.zeros(1, 4, a.chunks + 1, a.qubits)  # one chunk too many
    with pytest.raises(ValueError, match="cos must be"):
        native.amplitudes((u, ring), angles)
    with pytest.raises(ValueError, match="U3 must be"):
        native.amplitudes((u[:, :1], ring), torch.zeros(1, 4, a.chunks, a.qubits))


@pytest.mark.parametrize("gradient", ["autograd", "parameter_shift"])
def test_network_gradients_on_the_native_kernel_equal_the_torch_engine(gradient):
    """complex128 networks end to end: the native forward (with the parameter-shift backward, which
    stays on the fused engine) against kernel: torch."""
    torch.manual_seed(8)
    cfg = dict(qubits=3, layers=2, precision="complex128", gradient=gradient)
    nat = QuantumCritic(QNNConfig(**cfg, kernel="native"), 8)
    ref = QuantumCritic(QNNConfig(**cfg, kernel="torch"), 8)
    ref.load_state_dict(nat.state_dict())
    x = torch.rand(6, 8, dtype=torch.float64)
    for net in (nat, ref):
        net(x).pow(2).sum().backward()
    assert nat.native is not None and ref.native is None
    torch.testing.assert_close(nat.weights.grad, ref.weights.grad, rtol=0, atol=1e-10)
