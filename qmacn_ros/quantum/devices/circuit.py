"""A network's circuit as a Qiskit ``QuantumCircuit``, gate for gate as the engine simulates it.

Engine qubit j is Qiskit qubit j and is measured into clbit j. Qiskit counts its qubits little-endian
(qubit 0 is the least significant bit of a basis index), the engine big-endian; :func:`z_expectations`
reads Qiskit's ordering, so the two agree on every Pauli-Z product. Gates (docs/quantum.md "Circuit
structure"): the encoding rotation rx/ry/rz (after a Hadamard on every qubit for rz), U3 as Qiskit's
``u`` (the same matrix), the ring's CU3 as ``CU3Gate`` (controlled U3 with U3's phases, the engine's
CU3), CNOT as ``cx``, CZ as ``cz``. The input enters as encoding angles, either bound numbers or the
parameters ``x[0..C*q-1]`` (chunk c, qubit j at c*q + j; the zero padding included), so one circuit
serves a whole batch of inputs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import torch
from qiskit import QuantumCircuit
from qiskit.circuit import ParameterVector
from qiskit.circuit.library import CU3Gate
from qiskit.quantum_info import Statevector

from qmacn_ros.quantum.networks import QuantumNetwork


def angle_table(net: QuantumNetwork, x: np.ndarray) -> np.ndarray:
    """The encoding angles (N, C*q) float64 of inputs ``x`` (N, input_dim), zero padding included."""
    t, _ = net._check_input(torch.as_tensor(np.asarray(x, dtype=np.float64)))
    angles = net.ansatz.chunked_angles(t.double(), net.config.input_scale)
    return angles.reshape(angles.shape[0], -1).numpy()


def network_circuit(net: QuantumNetwork, angles: Sequence[float] | None = None,
                    measure: bool = True) -> QuantumCircuit:
    """The circuit of ``net`` with its current weights; encoding angles bound from ``angles`` (C*q,)
    or, with None, the parameters ``x[i]`` (bind them with :func:`bind_table`)."""
    a = net.ansatz
    n, width = a.qubits, a.chunks * a.qubits
    if angles is None:
        enc: Sequence = ParameterVector("x", width)
    else:
        enc = [float(v) for v in angles]
        if len(enc) != width:
            raise ValueError(f"{net.architecture()}: expected {width} encoding angles, got {len(enc)}")
    w = net.weights.detach().double().numpy()
    qc = QuantumCircuit(n, n if measure else 0, name=net.kind)
    if a.encoding == "rz":
        for j in range(n):
            qc.h(j)
    rotate = {"rx": qc.rx, "ry": qc.ry, "rz": qc.rz}[a.encoding]
    for k in range(a.blocks):
        c = k % a.chunks
        for j in range(n):
            rotate(enc[c * n + j], j)
        for j in range(n):
            qc.u(*(float(v) for v in w[k, j]), j)
        for i, (ctrl, tgt) in enumerate(a.pairs):
            if a.entangler == "cu3":
                qc.append(CU3Gate(*(float(v) for v in w[k, n + i])), [ctrl, tgt])
            elif a.entangler == "cnot":
                qc.cx(ctrl, tgt)
            else:
                qc.cz(ctrl, tgt)
    if measure:
        qc.measure(range(n), range(n))
    return qc


def bind_table(circuit: QuantumCircuit, angles: np.ndarray) -> list[Mapping]:
    """Aer's ``parameter_binds`` for one parametric circuit of :func:`network_circuit` and angles (N, C*q):
    parameters the transpiler dropped (e.g. never used) are left out."""
    angles = np.asarray(angles, dtype=np.float64)
    names = {p.name: p for p in circuit.parameters}
    binds = {}
    for i in range(angles.shape[1]):
        p = names.get(f"x[{i}]")
        if p is not None:
            binds[p] = angles[:, i].tolist()
    return [binds]


def counts_to_probabilities(counts: Sequence[Mapping[str, int]], n: int) -> np.ndarray:
    """Outcome frequencies (N, 2**n), Qiskit's ordering, from Aer's counts (bitstrings "c_{n-1}...c_0")."""
    out = np.zeros((len(counts), 2**n))
    for row, c in enumerate(counts):
        total = sum(c.values())
        for key, v in c.items():
            out[row, int(key.replace(" ", ""), 2)] = v / total
    return out


def measured_probabilities(circuit: QuantumCircuit) -> np.ndarray:
    """Exact outcome probabilities (2**c,) of a bound circuit's clbits 0..c-1 (Qiskit's ordering), each
    clbit measured once at the end: its statevector without the measurements, marginalised onto the
    measured qubits (so a transpiled circuit's layout and routing are read off its measurements)."""
    measured: dict[int, int] = {}
    body = QuantumCircuit(circuit.num_qubits)
    for inst in circuit.data:
        qubits = [circuit.find_bit(q).index for q in inst.qubits]
        if inst.operation.name == "measure":
            measured[circuit.find_bit(inst.clbits[0]).index] = qubits[0]
        elif inst.operation.name not in ("barrier", "delay"):
            body.append(inst.operation, qubits)
    if sorted(measured) != list(range(circuit.num_clbits)):
        raise ValueError(f"every clbit must be measured once; measured: {sorted(measured)}")
    return Statevector(body).probabilities(qargs=[measured[c] for c in range(circuit.num_clbits)])


def z_expectations(probs: np.ndarray, observables: Sequence[Sequence[int]], n: int) -> np.ndarray:
    """<Z_w0 Z_w1 ...> (N, len(observables)) from outcome probabilities (N, 2**n) in Qiskit's ordering."""
    bits = (np.arange(2**n)[:, None] >> np.arange(n)) & 1
    signs = 1 - 2 * bits  # (2**n, n): Z eigenvalue of qubit j in outcome i
    table = np.stack([np.prod(signs[:, list(o)], axis=1) for o in observables], axis=1)
    return np.asarray(probs, dtype=np.float64) @ table


__all__ = ["angle_table", "bind_table", "counts_to_probabilities", "measured_probabilities",
           "network_circuit", "z_expectations"]
