"""Backends that estimate a network's observables <O> for a batch of inputs.

Each is an :class:`Estimator`: ``expectations(net, x)`` takes a network (its current weights) and
inputs (N, input_dim) and returns <O> (N, n_outputs) float64, the values the network's readout
(beta * <O>) turns into logits or a value. :class:`EngineBackend` is the model's own simulator with
overridden noise and shots (exact, depolarizing, amplitude damping, readout error, S shots);
:class:`AerDevice` is Qiskit Aer on a transpiled circuit with a device's calibrated noise and S shots
(one Aer call per batch: the input angles are the circuit's parameters).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
import torch
from qiskit_aer import AerSimulator

from qmacn_ros.quantum.devices.circuit import (
    angle_table,
    bind_table,
    counts_to_probabilities,
    network_circuit,
    z_expectations,
)
from qmacn_ros.quantum.devices.device import DeviceCircuit, compile_for_device, fake_backend
from qmacn_ros.quantum.networks import QuantumActor, QuantumCritic, QuantumNetwork


class Estimator(Protocol):
    """Something that estimates a network's observables on a batch of inputs."""

    name: str

    def expectations(self, net: QuantumNetwork, x: np.ndarray) -> np.ndarray:
        """<O> (N, n_outputs) float64 for inputs x (N, input_dim)."""
        ...


def _weights_key(net: QuantumNetwork) -> tuple[int, int, int]:
    return (id(net), *net._weights_key())


def twin(net: QuantumNetwork, **changes: object) -> QuantumNetwork:
    """A network of the same shape and weights whose config has ``changes`` (e.g. depolarizing=0.01);
    built without touching torch's global random state. A network on the native kernel keeps it where
    it applies (kernel auto), so that noise, which that kernel does not simulate, can be changed too."""
    if net.config.kernel == "native":
        changes = {"kernel": "auto", **changes}
    config = replace(net.config, **changes)
    with torch.random.fork_rng():
        if isinstance(net, QuantumActor):
            other: QuantumNetwork = QuantumActor(config, net.input_dim, net.n_actions)
        elif isinstance(net, QuantumCritic):
            other = QuantumCritic(config, net.input_dim)
        else:
            raise TypeError(f"not a quantum actor or critic: {type(net).__name__}")
    other.load_state_dict(net.state_dict())
    return other


@dataclass
class EngineBackend:
    """The engine (quantum/networks.py) with ``changes`` to the network's QNNConfig, e.g.
    ``{"depolarizing": 0.01}``, ``{"readout_error": 0.02}``, ``{"shots": 1024}``, ``{}`` (as configured)."""

    name: str
    changes: dict = field(default_factory=dict)
    _twins: dict = field(default_factory=dict, repr=False)

    def expectations(self, net: QuantumNetwork, x: np.ndarray) -> np.ndarray:
        key = _weights_key(net)
        if key not in self._twins:
            self._twins[key] = twin(net, **self.changes) if self.changes else net
        with torch.no_grad():
            values = self._twins[key].expectations(torch.as_tensor(np.asarray(x, dtype=np.float32)))
        return values.double().numpy()


@dataclass
class AerDevice:
    """Aer on the offline device ``device`` (:func:`fake_backend`): the network's circuit transpiled for it
    once per network and weights (parametric in the input angles), simulated as a density matrix
    with the device's noise on the used qubits, ``shots`` samples per input; ``seed`` fixes the
    transpiler and, advanced by one per call, Aer's sampling."""

    device: str
    shots: int = 1024
    seed: int = 0
    optimization_level: int = 3
    idle_noise: bool = True
    name: str = ""
    _compiled: dict = field(default_factory=dict, repr=False)
    _calls: int = field(default=0, repr=False)

    def __post_init__(self) -> None:
        if self.shots < 1:
            raise ValueError(f"{self.device}: shots must be >= 1, got {self.shots}")
        self.backend = fake_backend(self.device)
        self.name = self.name or self.backend.name

    def compiled(self, net: QuantumNetwork) -> DeviceCircuit:
        """The network's circuit for this device (cached while its weights hold)."""
        key = _weights_key(net)
        if key not in self._compiled:
            self._compiled[key] = compile_for_device(network_circuit(net), self.backend,
                                                     self.optimization_level, self.seed, self.idle_noise)
        return self._compiled[key]

    def expectations(self, net: QuantumNetwork, x: np.ndarray) -> np.ndarray:
        dc = self.compiled(net)
        circuit = dc.compact
        simulator = AerSimulator(method="density_matrix", noise_model=dc.noise_model, max_parallel_threads=1)
        binds = bind_table(circuit, angle_table(net, x)) if circuit.parameters else None
        self._calls += 1
        result = simulator.run(circuit, parameter_binds=binds, shots=self.shots,
                               seed_simulator=self.seed + self._calls).result()
        counts = result.get_counts()
        counts = [counts] if isinstance(counts, dict) else counts
        n = net.ansatz.qubits
        return z_expectations(counts_to_probabilities(counts, n), net.ansatz.observables, n)


__all__ = ["AerDevice", "EngineBackend", "Estimator", "twin"]
