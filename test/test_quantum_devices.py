"""The device layer (qmacn_ros/quantum/devices) against the engine, the QASM export and Qiskit Aer.

The cross-check of issue #28 item 3: the engine's noisy density-matrix simulation and Aer's
density-matrix simulation of the same circuits with the same channels (depolarizing and amplitude
damping after every gate, readout bit flips) give the same expectations; noise-free, the engine and
Qiskit's statevector agree, and the circuit transpiled for a device's native gates and coupling map
(parametric in the inputs, bound afterwards) gives the same expectations as the untranspiled one.
Tolerances: 1e-6 for exact comparisons (the networks return float32; complex128 inside); for
shot-sampled readout 5 standard errors of the estimate.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from qiskit import QuantumCircuit
from qiskit.quantum_info import Statevector
from qiskit_aer import AerSimulator

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.devices import (
    AerDevice,
    EngineBackend,
    angle_table,
    compile_for_device,
    engine_noise_circuit,
    fake_backend,
    network_circuit,
    readout_noise_model,
    z_expectations,
)
from qmacn_ros.quantum.devices.circuit import bind_table, counts_to_probabilities, measured_probabilities
from qmacn_ros.quantum.qasm import to_qasm

EXACT = 1e-6
SHAPES = [  # (qubits, layers, input_dim, outputs, encoding, entangler)
    (4, 3, 7, 5, "rx", "cu3"),  # the default actor's shape
    (3, 2, 5, 4, "rz", "cnot"),
    (2, 1, 3, 1, "ry", "cz"),
]
SMALL_DEVICE = "fake_manila"  # 5 qubits: its noise model builds in a fraction of a second


def _net(shape, seed: int = 0, **noise) -> QuantumActor | QuantumCritic:
    q, layers, dim, outputs, encoding, entangler = shape
    cfg = QNNConfig(qubits=q, layers=layers, encoding=encoding, entangler=entangler, precision="complex128",
                    **noise)
    torch.manual_seed(seed)
    return QuantumCritic(cfg, dim) if outputs == 1 else QuantumActor(cfg, dim, outputs)


def _inputs(net, n: int = 4, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.5, 1.0, (n, net.input_dim))


def _engine(net, x) -> np.ndarray:
    with torch.no_grad():
        return net.expectations(torch.tensor(x)).double().numpy()


def _aer_density(circuit: QuantumCircuit, net) -> np.ndarray:
    c = circuit.copy()
    c.save_probabilities()
    probs = AerSimulator(method="density_matrix").run(c).result().data(0)["probabilities"]
    return z_expectations(np.asarray(probs)[None], net.ansatz.observables, net.ansatz.qubits)[0]


@pytest.mark.parametrize("shape", SHAPES)
def test_noise_free_engine_equals_qiskit_statevector(shape):
    net = _net(shape)
    x = _inputs(net)
    probs = np.stack([Statevector(network_circuit(net, a, measure=False)).probabilities()
                      for a in angle_table(net, x)])
    ours = z_expectations(probs, net.ansatz.observables, net.ansatz.qubits)
    assert np.abs(ours - _engine(net, x)).max() < EXACT
    assert np.abs(ours).max() > 0.05  # not a trivially zero readout


@pytest.mark.parametrize("shape", SHAPES)
def test_circuit_equals_the_qasm_export(shape):
    net = _net(shape)
    x = _inputs(net, 2)
    for row, angles in zip(x, angle_table(net, x), strict=True):
        exported = QuantumCircuit.from_qasm_str(to_qasm(net, torch.tensor(row), measure=False))
        ours = network_circuit(net, angles, measure=False)
        assert Statevector(exported).equiv(Statevector(ours))


@pytest.mark.parametrize(("shape", "p", "gamma"), [(SHAPES[0], 0.03, 0.02), (SHAPES[1], 0.02, 0.0),
                                                   (SHAPES[2], 0.0, 0.05)])
def test_noisy_engine_equals_aer_density_matrix(shape, p, gamma):
    noisy = _net(shape, depolarizing=p, amplitude_damping=gamma)
    clean = _net(shape)
    x = _inputs(noisy, 3)
    circuits = [engine_noise_circuit(network_circuit(noisy, a, measure=False), p, gamma)
                for a in angle_table(noisy, x)]
    aer = np.stack([_aer_density(c, noisy) for c in circuits])
    engine = _engine(noisy, x)
    assert np.abs(aer - engine).max() < EXACT
    assert np.abs(engine - _engine(clean, x)).max() > 1e-3  # the noise is visible at these strengths


def test_engine_readout_error_equals_aer_readout_error_within_shot_noise():
    r, shots = 0.05, 40_000
    net = _net(SHAPES[0], readout_error=r)
    x = _inputs(net, 3)
    exact = _engine(net, x)
    circuit = network_circuit(net)
    binds = bind_table(circuit, angle_table(net, x))
    result = AerSimulator(noise_model=readout_noise_model(r, 4)).run(
        circuit, parameter_binds=binds, shots=shots, seed_simulator=7).result()
    sampled = z_expectations(counts_to_probabilities(result.get_counts(), 4), net.ansatz.observables, 4)
    tolerance = 5 * np.sqrt((1 - exact**2) / shots)
    assert (np.abs(sampled - exact) < tolerance).all()
    assert np.abs(exact - _engine(_net(SHAPES[0]), x)).max() > 0.01  # without readout error it differs


@pytest.mark.parametrize("shape", SHAPES[:2])
def test_transpiled_circuit_gives_the_untranspiled_expectations(shape):
    net = _net(shape)
    x = _inputs(net, 3)
    device = compile_for_device(network_circuit(net), fake_backend(SMALL_DEVICE), idle_noise=False)
    native = set(fake_backend(SMALL_DEVICE).operation_names)
    assert {inst.operation.name for inst in device.transpiled.data} <= native
    coupling = {tuple(e) for e in fake_backend(SMALL_DEVICE).coupling_map.get_edges()}
    two = [tuple(device.transpiled.find_bit(q).index for q in i.qubits) for i in device.transpiled.data
           if len(i.qubits) == 2]
    assert two and set(two) <= coupling
    for row, angles in enumerate(angle_table(net, x)):
        binds = bind_table(device.compact, angles[None])[0]
        bound = device.compact.assign_parameters({p: v[0] for p, v in binds.items()})
        probs = measured_probabilities(bound)[None]
        ours = z_expectations(probs, net.ansatz.observables, net.ansatz.qubits)[0]
        assert np.abs(ours - _engine(net, x[row:row + 1])[0]).max() < EXACT


def test_aer_device_is_seeded_batched_and_noisier_than_exact():
    net = _net(SHAPES[1])
    x = _inputs(net, 6)
    exact = EngineBackend("exact").expectations(net, x)
    device = AerDevice(SMALL_DEVICE, shots=2000, seed=3)
    first = device.expectations(net, x)
    again = AerDevice(SMALL_DEVICE, shots=2000, seed=3).expectations(net, x)
    assert first.shape == exact.shape == (6, 4)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first).max() <= 1.0
    assert np.abs(first).mean() < np.abs(exact).mean()  # the device's noise contracts <O> towards 0
    assert np.abs(first - exact).max() < 0.5


def test_engine_backend_overrides_the_config_and_keeps_torch_random_state():
    net = _net(SHAPES[0])
    x = _inputs(net)
    state = torch.random.get_rng_state()
    noisy = EngineBackend("p", {"depolarizing": 0.05}).expectations(net, x)
    assert torch.equal(state, torch.random.get_rng_state())
    assert np.abs(noisy).mean() < np.abs(_engine(net, x)).mean()
    exact = EngineBackend("exact").expectations(net, x)
    np.testing.assert_array_equal(exact, _engine(net, x.astype(np.float32)))


def test_unknown_device_lists_the_known_ones():
    with pytest.raises(ValueError, match="fake_sherbrooke"):
        fake_backend("fake_nowhere")
