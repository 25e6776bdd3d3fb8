"""The engine's noise channels (quantum/circuit.py, quantum/readout.py) stated for Qiskit Aer.

The engine applies, after every gate and on every qubit the gate touches, depolarizing(p)
rho -> (1 - p) rho + p/3 (X rho X + Y rho Y + Z rho Z) and then amplitude damping(gamma); the readout
flips each measured bit with probability r. Here the same channels are Aer ``QuantumError``s placed
in the circuit after each gate (so they follow the engine's gate granularity exactly: the CU3 is
one two-qubit gate, written as a ``UnitaryGate`` because Aer's density-matrix method has no ``cu3``),
and the readout error is an Aer ``ReadoutError`` on every qubit. (Aer's ``depolarizing_error(lam)``
is the same channel with lam = 4p/3; the Pauli form states p directly.)
"""

from __future__ import annotations

from qiskit import QuantumCircuit
from qiskit.circuit.library import UnitaryGate
from qiskit_aer.noise import NoiseModel, QuantumError, ReadoutError, amplitude_damping_error, pauli_error

_NOT_GATES = ("measure", "barrier", "delay")


def engine_channels(p: float, gamma: float) -> list[QuantumError]:
    """The single-qubit channels the engine applies after a gate, in its order (depolarizing first)."""
    if not 0.0 <= p <= 0.75 or not 0.0 <= gamma <= 1.0:
        raise ValueError(f"need 0 <= p <= 0.75 and 0 <= gamma <= 1, got p={p}, gamma={gamma}")
    out = []
    if p > 0:
        out.append(pauli_error([("I", 1 - p), ("X", p / 3), ("Y", p / 3), ("Z", p / 3)]))
    if gamma > 0:
        out.append(amplitude_damping_error(gamma))
    return out


def engine_noise_circuit(circuit: QuantumCircuit, p: float, gamma: float) -> QuantumCircuit:
    """``circuit`` (bound, untranspiled) with the engine's channels after every gate on each of its qubits;
    CU3 gates become ``UnitaryGate``s of the same matrix."""
    channels = engine_channels(p, gamma)
    out = circuit.copy_empty_like()
    for inst in circuit.data:
        op = inst.operation
        if op.name == "cu3":
            op = UnitaryGate(op.to_matrix(), label="cu3")
        out.append(op, inst.qubits, inst.clbits)
        if inst.operation.name in _NOT_GATES:
            continue
        for q in inst.qubits:
            for channel in channels:
                out.append(channel, [q])
    return out


def readout_noise_model(r: float, n: int) -> NoiseModel:
    """An Aer noise model with the engine's readout error r (bit flip, both ways) on qubits 0..n-1."""
    if not 0.0 <= r <= 0.5:
        raise ValueError(f"readout error must be in [0, 0.5], got {r}")
    model = NoiseModel()
    if r > 0:
        for q in range(n):
            model.add_readout_error(ReadoutError([[1 - r, r], [r, 1 - r]]), [q])
    return model


__all__ = ["engine_channels", "engine_noise_circuit", "readout_noise_model"]
