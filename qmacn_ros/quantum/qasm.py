"""OpenQASM 2.0 export (qelib1.inc gates) of a network with its parameters and one input bound.

Gate mapping (docs/quantum.md): RX/RY/RZ -> rx/ry/rz, U3 -> u3 (same matrix convention), CNOT -> cx,
CZ -> cz, the initial Hadamards of the rz encoding -> h. CU3 (controlled U3 *with* U3's phases) is
written out as the standard exact decomposition

    u1((l+p)/2) c;  u1((l-p)/2) t;  cx c,t;  u3(-t/2, 0, -(p+l)/2) t;  cx c,t;  u3(t/2, p, 0) t;

because qelib1.inc's own ``cu3`` differs between versions by the control phase u1((l+p)/2).
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from torch import Tensor

from qmacn_ros.quantum.circuit import reference_probabilities
from qmacn_ros.quantum.networks import QuantumNetwork

#: program lines of :func:`to_qasm` that are not gates
_NOT_GATES = ("OPENQASM", "include", "qreg", "creg", "measure")


def _f(v: float) -> str:
    return repr(float(v))


def _cu3(c: int, t: int, th: float, ph: float, la: float) -> Iterator[str]:
    yield f"u1({_f((la + ph) / 2)}) q[{c}];"
    yield f"u1({_f((la - ph) / 2)}) q[{t}];"
    yield f"cx q[{c}],q[{t}];"
    yield f"u3({_f(-th / 2)},0,{_f(-(ph + la) / 2)}) q[{t}];"
    yield f"cx q[{c}],q[{t}];"
    yield f"u3({_f(th / 2)},{_f(ph)},0) q[{t}];"


def to_qasm(net: QuantumNetwork, x: Tensor, measure: bool = True) -> str:
    """The circuit of ``net`` for the single input ``x`` (input_dim,) as an OpenQASM 2.0 program."""
    x, _ = net._check_input(torch.as_tensor(x, dtype=torch.float64).reshape(1, -1))
    a = net.ansatz
    n = a.qubits
    angles = a.chunked_angles(x.double(), net.config.input_scale)[0].tolist()  # (C, q)
    w = net.weights.detach().double().tolist()
    lines = [
        "OPENQASM 2.0;",
        'include "qelib1.inc";',
        f"// qmacn_ros {net.architecture()}",
        f"// measured observables: {', '.join(net.observable_names())}; output = beta * <O> with beta = "
        f"{_f(net.config.beta)}",
    ]
    if net.config.noisy or net.config.shots or net.config.readout_error:
        lines.append("// the ideal circuit: the configured shots/noise model is not part of the export")
    lines += [f"qreg q[{n}];", f"creg c[{n}];"]
    if a.encoding == "rz":
        lines += [f"h q[{j}];" for j in range(n)]
    for k in range(a.blocks):
        lines.append(f"// block {k}: layer {k // a.chunks}, input chunk {k % a.chunks}")
        chunk = angles[k % a.chunks]
        lines += [f"{a.encoding}({_f(chunk[j])}) q[{j}];" for j in range(n)]
        lines += [f"u3({_f(w[k][j][0])},{_f(w[k][j][1])},{_f(w[k][j][2])}) q[{j}];" for j in range(n)]
        for i, (c, t) in enumerate(a.pairs):
            if a.entangler == "cu3":
                lines += list(_cu3(c, t, *w[k][n + i]))
            else:
                lines.append(f"{'cx' if a.entangler == 'cnot' else 'cz'} q[{c}],q[{t}];")
    if measure:
        lines.append("measure q -> c;")
    return "\n".join(lines) + "\n"


def exact_expectations(net: QuantumNetwork, x: Tensor) -> dict[str, float]:
    """The ideal circuit's <O> for one input (complex128, gate by gate, no shots or noise), by name."""
    x, _ = net._check_input(torch.as_tensor(x, dtype=torch.float64).reshape(1, -1))
    a = net.ansatz
    angles = a.chunked_angles(x.double(), net.config.input_scale)
    with torch.no_grad():
        probs = reference_probabilities(a, net.weights.detach().double(), angles, torch.complex128)
        values = (probs @ net.table.double())[0].tolist()
    return dict(zip(net.observable_names(), values, strict=True))


def qasm_stats(program: str) -> dict[str, int]:
    """Gate counts and depth of an OpenQASM 2.0 program written by :func:`to_qasm`: ``gates`` (every
    qelib1 gate), ``two_qubit_gates`` and ``depth`` (layers of gates when each starts as soon as its qubits
    are free; the final measurement not counted). Only gate lines on ``q[i]`` are read."""
    level: dict[int, int] = {}
    gates = two = 0
    for line in program.splitlines():
        head, _, operands = line.rpartition(" ")
        name = head.split("(", 1)[0]
        if not head or line.startswith("//") or name in _NOT_GATES or not operands.startswith("q["):
            continue
        wires = [int(w[2:-1]) for w in operands.rstrip(";").split(",")]
        layer = 1 + max(level.get(w, 0) for w in wires)
        level.update(dict.fromkeys(wires, layer))
        gates += 1
        two += len(wires) == 2
    return {"gates": gates, "two_qubit_gates": two, "depth": max(level.values(), default=0)}


def circuit_stats(net: QuantumNetwork) -> dict[str, int]:
    """What a network costs on a device: qubits, trainable parameters, re-uploading blocks, and
    :func:`qasm_stats` of its exported circuit (CU3 as 2 cx + 4 one-qubit gates, docs/quantum.md)."""
    program = to_qasm(net, torch.zeros(net.input_dim, dtype=torch.float64), measure=False)
    return {"qubits": net.ansatz.qubits, "parameters": net.num_parameters(), "blocks": net.ansatz.blocks,
            **qasm_stats(program)}


__all__ = ["circuit_stats", "exact_expectations", "qasm_stats", "to_qasm"]
