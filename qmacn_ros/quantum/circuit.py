"""The ansatz shared by the quantum actor and critic, and a gate-by-gate reference simulation.

Structure (docs/quantum.md): the input x (input_dim features) is zero-padded to C = ceil(input_dim / q)
chunks of q features. For layer l = 0..L-1 and chunk c = 0..C-1 (block k = l*C + c):
  encoding  : one rotation ``encoding``(input_scale * x[c*q + j]) on qubit j        (state encoder, Sec. 3-B)
  trainable : U3(w[k, j]) on qubit j, then the ring of ``entangler`` gates on (j, j+1 mod q)
              with CU3(w[k, q + j]) for the CU3 entangler                            (PQC, Sec. 3-B)
This is data re-uploading (Perez-Salinas et al.): the whole input is encoded again in every layer.
Measured observables are Pauli-Z products (Eqs. obs:actor, obs:critic: M_a, M_c diagonal).
With the ``rz`` encoding the circuit starts with a Hadamard on every qubit (RZ on |0> is a phase).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from qmacn_ros.quantum import engine, gates
from qmacn_ros.quantum.config import QNNConfig


def ring_pairs(n: int) -> tuple[tuple[int, int], ...]:
    """(control, target) pairs of the entangling ring."""
    if n == 1:
        return ()
    if n == 2:
        return ((0, 1),)
    return tuple((j, (j + 1) % n) for j in range(n))


def default_observables(n: int, count: int) -> tuple[tuple[int, ...], ...]:
    """First ``count`` of Z_0..Z_{n-1}, then Z_j Z_{j+1}, then 3-qubit windows, ... (wire tuples)."""
    obs: list[tuple[int, ...]] = []
    for order in range(1, n + 1):
        obs.extend(tuple(range(j, j + order)) for j in range(n - order + 1))
    if count > len(obs):
        raise ValueError(f"{count} observables need more than {n} qubits (at most {len(obs)})")
    return tuple(obs[:count])


def observable_name(wires: tuple[int, ...]) -> str:
    """'Z0Z1' for (0, 1)."""
    return "".join(f"Z{w}" for w in wires)


@dataclass(frozen=True)
class Ansatz:
    """The circuit shape: everything but the parameter values and the input."""

    qubits: int
    layers: int
    input_dim: int
    encoding: str
    entangler: str
    observables: tuple[tuple[int, ...], ...]

    @classmethod
    def from_config(cls, config: QNNConfig, input_dim: int, n_outputs: int) -> Ansatz:
        if input_dim < 1:
            raise ValueError(f"input_dim must be >= 1, got {input_dim}")
        return cls(
            qubits=config.qubits,
            layers=config.layers,
            input_dim=input_dim,
            encoding=config.encoding,
            entangler=config.entangler,
            observables=default_observables(config.qubits, n_outputs),
        )

    @property
    def chunks(self) -> int:
        return math.ceil(self.input_dim / self.qubits)

    @property
    def blocks(self) -> int:
        return self.layers * self.chunks

    @property
    def pairs(self) -> tuple[tuple[int, int], ...]:
        return ring_pairs(self.qubits)

    @property
    def weight_shape(self) -> tuple[int, int, int]:
        """(blocks, gates per block, 3): U3 angles of each qubit, then CU3 angles of each ring pair."""
        rows = self.qubits + (len(self.pairs) if self.entangler == "cu3" else 0)
        return (self.blocks, rows, 3)

    def chunked_angles(self, x: Tensor, input_scale: float) -> Tensor:
        """Encoding angles (B, C, q) from inputs (B, input_dim), zero-padded."""
        pad = self.chunks * self.qubits - self.input_dim
        if pad:
            x = torch.nn.functional.pad(x, (0, pad))
        return (input_scale * x).reshape(x.shape[0], self.chunks, self.qubits)


_ENCODERS = {"rx": gates.rx, "ry": gates.ry, "rz": gates.rz}


def entangler_matrix(ansatz: Ansatz, angles: Tensor | None, dtype: torch.dtype) -> Tensor:
    """(…, 4, 4) matrix of one ring gate; ``angles`` (…, 3) for CU3."""
    if ansatz.entangler == "cu3":
        assert angles is not None
        return gates.cu3(angles[..., 0], angles[..., 1], angles[..., 2])
    return gates.cnot(dtype) if ansatz.entangler == "cnot" else gates.cz(dtype)


def hadamard(dtype: torch.dtype) -> Tensor:
    return torch.tensor(gates.HADAMARD, dtype=dtype)


def reference_probabilities(
    ansatz: Ansatz,
    weights: Tensor,
    angles: Tensor,
    dtype: torch.dtype,
    noise: tuple[float, float] = (0.0, 0.0),
) -> Tensor:
    """Basis-state probabilities (*S, B, 2**q) by applying every gate in turn.

    ``weights`` (*S, blocks, rows, 3) with at most one leading "parameter set" dim S; ``angles``
    (B, C, q) from :meth:`Ansatz.chunked_angles`. With ``noise`` = (depolarizing p, amplitude-damping
    gamma) not zero, a density matrix is evolved and the channels act on every qubit a gate touches,
    after the gate (depolarizing first).
    """
    n, b, d = ansatz.qubits, angles.shape[0], 2**ansatz.qubits
    real = torch.float64 if dtype == torch.complex128 else torch.float32
    weights, angles = weights.to(real), angles.to(real)
    sets = weights.shape[:-3]
    if len(sets) > 1:
        raise ValueError("weights may have at most one leading dimension")
    noisy = noise[0] > 0 or noise[1] > 0
    kraus = noise_kraus(noise[0], noise[1], dtype)
    lead = (*sets, b)
    if noisy:
        state = torch.zeros(*lead, d, d, dtype=dtype)
        state[..., 0, 0] = 1
    else:
        state = engine.zero_state(lead, n, dtype)
    # shared weights: (*S, 2, 2) matrices; per-sample encodings: (1?, B, 2, 2)
    sample_dims = (1,) * len(sets)

    def gate(mat: Tensor, wires: tuple[int, ...]) -> None:
        nonlocal state
        if noisy:
            state = engine.apply_gate_dm(state, mat, wires, n)
            for w in wires:
                for channel in kraus:
                    state = engine.apply_channel_dm(state, channel, w, n)
        else:
            state = engine.apply_gate(state, mat, wires, n)

    if ansatz.encoding == "rz":
        for j in range(n):
            gate(hadamard(dtype), (j,))
    enc = _ENCODERS[ansatz.encoding]
    for k in range(ansatz.blocks):
        chunk = angles[:, k % ansatz.chunks, :]
        for j in range(n):
            gate(enc(chunk[:, j]).reshape(*sample_dims, b, 2, 2), (j,))
        for j in range(n):
            w = weights[..., k, j, :]
            gate(gates.u3(w[..., 0], w[..., 1], w[..., 2]), (j,))
        for i, pair in enumerate(ansatz.pairs):
            a = weights[..., k, n + i, :] if ansatz.entangler == "cu3" else None
            gate(entangler_matrix(ansatz, a, dtype), pair)
    if noisy:
        return torch.diagonal(state, dim1=-2, dim2=-1).real
    return engine.probabilities(state)


def noise_kraus(p: float, gamma: float, dtype: torch.dtype) -> list[list[Tensor]]:
    """Kraus sets of the enabled channels, in order: depolarizing(p), amplitude damping(gamma)."""
    out: list[list[Tensor]] = []
    if p > 0:
        eye = torch.eye(2, dtype=dtype)
        x = torch.tensor([[0, 1], [1, 0]], dtype=dtype)
        y = torch.tensor([[0, -1j], [1j, 0]], dtype=dtype)
        z = torch.tensor([[1, 0], [0, -1]], dtype=dtype)
        out.append([math.sqrt(1 - p) * eye] + [math.sqrt(p / 3) * m for m in (x, y, z)])
    if gamma > 0:
        k0 = torch.tensor([[1, 0], [0, math.sqrt(1 - gamma)]], dtype=dtype)
        k1 = torch.tensor([[0, math.sqrt(gamma)], [0, 0]], dtype=dtype)
        out.append([k0, k1])
    return out


__all__ = [
    "Ansatz",
    "default_observables",
    "noise_kraus",
    "observable_name",
    "reference_probabilities",
    "ring_pairs",
]
