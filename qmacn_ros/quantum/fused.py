"""Fast noise-free simulation: every block fused into one shared 2^q x 2^q matrix.

An encoding layer of single-qubit rotations is V D(x) V^dagger with a fixed V (H^{(x)q} for RX,
(S H)^{(x)q} for RY, I for RZ) and a per-sample *diagonal* D(x) = exp(-i/2 sum_j a_j Z_j). The fixed V
is absorbed into the neighbouring trainable blocks T_k, so the circuit is

    psi = (T_{K-1} V) D_{K-1} (V^dag T_{K-2} V) D_{K-2} ... (V^dag T_0 V) D_0 (V^dag psi_0)

with V^dag psi_0 the uniform vector for all three encodings. Per block and sample that is one
elementwise phase and one product with a shared matrix; the per-sample work has no Python loop
over the batch. The matrices M_k depend only on the weights: they are built once per forward for
all blocks together (and cached by the networks while the weights do not change).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from qmacn_ros.quantum import engine, gates
from qmacn_ros.quantum.circuit import Ansatz, entangler_matrix
from qmacn_ros.quantum.fused_adjoint import propagate, ring_rows


def _kron_all(mat: Tensor, n: int) -> Tensor:
    out = mat
    for _ in range(n - 1):
        out = torch.kron(out, mat)
    return out


class FusedCircuit:
    """Fused simulator of one :class:`Ansatz` at one complex precision.

    ``adjoint`` (default True): differentiable calls use the hand-written backward passes of
    fused_adjoint.py (adjoint-method state propagation, controlled-U3 ring by gathers); False: plain
    torch ops throughout, differentiated by autograd (the same numbers to float rounding, slower; kept
    as the reference and for the side-by-side bench).
    """

    def __init__(self, ansatz: Ansatz, dtype: torch.dtype, adjoint: bool = True) -> None:
        self.ansatz = ansatz
        self.dtype = dtype
        self.adjoint = adjoint
        self.real_dtype = torch.float64 if dtype == torch.complex128 else torch.float32
        n = ansatz.qubits
        self.dim = 2**n
        h = torch.tensor(gates.HADAMARD, dtype=dtype)
        if ansatz.encoding == "rx":
            v1 = h
        elif ansatz.encoding == "ry":
            v1 = torch.diag(torch.tensor([1, 1j], dtype=dtype)) @ h
        else:
            v1 = torch.eye(2, dtype=dtype)
        self._v1 = v1  # V = v1^{(x)q}
        vc = _kron_all(v1, n).conj()  # psi_row @ conj(V) = (V^dagger psi)_row
        right = torch.stack([vc] * (ansatz.blocks - 1) + [torch.eye(self.dim, dtype=dtype)])
        if ansatz.pairs and ansatz.entangler != "cu3":
            # a constant ring: fold its matrix into the right factor, (Ring V)^T-form rows @ Ring^T
            ring = torch.eye(self.dim, dtype=dtype)
            for pair in ansatz.pairs:
                ring = engine.apply_gate(ring, entangler_matrix(ansatz, None, dtype), pair, n)
            right = ring @ right  # ring holds Ring^T (rows are images of basis states)
        self._right = right.contiguous()  # (K, d, d): rows_after_U3 @ right = M_k^T
        self._signs = engine.z_signs(n, self.real_dtype)  # (q, 2^q)
        self.table = engine.z_product_table(n, list(ansatz.observables), self.real_dtype)

    def block_matrices(self, weights: Tensor, blocks: slice = slice(None)) -> Tensor:
        """Row-form block matrices (*S, K, 2^q, 2^q) from weights (*S, K, rows, 3).

        ``blocks`` says which of the circuit's blocks ``weights`` holds (default: all of them).

        Row b of (T V)^T is the state T V e_b: start from the Kronecker product of the U3 gates
        (with V's single-qubit factor folded in), apply the ring to those row states, and multiply
        by conj(V) on the right for all blocks but the last (M_k^T = V^T T_k^T conj(V)). A constant
        ring (CNOT, CZ) is a precomputed factor of that right-hand matrix.
        """
        a, n = self.ansatz, self.ansatz.qubits
        w = weights.to(self.real_dtype)
        if self.adjoint:  # one U3 build for the qubits' U3s and the CU3 targets: (*S, K, rows, 2, 2)
            every = gates.u3(w[..., 0], w[..., 1], w[..., 2])
            u = every[..., :n, :, :] @ self._v1
        else:
            u = gates.u3(w[..., :n, 0], w[..., :n, 1], w[..., :n, 2]) @ self._v1  # (*S, K, q, 2, 2)
        ut = u.transpose(-1, -2)
        rows = ut[..., 0, :, :]
        for j in range(1, n):
            f = ut[..., j, :, :]
            size = rows.shape[-1] * 2
            rows = (rows[..., :, None, :, None] * f[..., None, :, None, :]).reshape(*f.shape[:-2], size, size)
        if a.pairs and a.entangler == "cu3" and self.adjoint:
            rows = ring_rows(rows, every[..., n:, :, :], a.pairs, n)
        elif a.pairs and a.entangler == "cu3":
            ring = entangler_matrix(a, w[..., n:, :], self.dtype)  # (*S, K, pairs, 4, 4)
            for i, pair in enumerate(a.pairs):
                rows = engine.apply_gate(rows, ring[..., i, :, :], pair, n)
        return rows @ self._right[blocks]

    def prepare(self, weights: Tensor) -> Tensor:
        """What :meth:`probabilities` takes as its prepared form of ``weights``: the block matrices."""
        return self.block_matrices(weights)

    def phases(self, angles: Tensor, chunk_major: bool = False) -> Tensor:
        """Per-sample diagonals D (*P, B, C, 2^q) = exp(-i/2 * sum_j a_j z_j(b)) from angles (*P, B, C, q);
        ``chunk_major``: laid out (C, *P, B, 2^q) instead (contiguous per chunk)."""
        angles = angles.to(self.real_dtype)
        if chunk_major:
            angles = angles.movedim(-2, 0)
        theta = -0.5 * (angles @ self._signs)
        return torch.complex(torch.cos(theta), torch.sin(theta))  # (torch.polar is ~10x slower)

    def amplitudes(self, matrices: Tensor, angles: Tensor) -> Tensor:
        """Final state (*S, B, 2^q) from block matrices (*S, K, d, d) and angles (B, C, q) shared by
        every parameter set, or (*S, B, C, q) with one input batch per set (stacked runs)."""
        chunks = self.ansatz.chunks
        if self.adjoint:
            phases = self.phases(angles, chunk_major=True)  # (C, *S?, B, d)
            if torch.is_grad_enabled() and (matrices.requires_grad or phases.requires_grad):
                return propagate(matrices, phases)
            psi = (phases[0] * (1.0 / math.sqrt(self.dim))) @ matrices[..., 0, :, :]
            for k in range(1, matrices.shape[-3]):
                psi = psi.mul_(phases[k % chunks]) @ matrices[..., k, :, :]
            return psi
        phases = self.phases(angles)  # (*S?, B, C, d)
        lead = matrices.shape[:-3]
        first = phases[..., 0, :] * (1.0 / math.sqrt(self.dim))
        psi = first.expand(*lead, *first.shape[-2:]) @ matrices[..., 0, :, :]
        for k in range(1, matrices.shape[-3]):
            psi = (psi * phases[..., k % chunks, :]) @ matrices[..., k, :, :]
        return psi

    def probabilities(self, weights: Tensor, angles: Tensor, matrices: Tensor | None = None) -> Tensor:
        """|psi|^2 (*S, B, 2^q); pass precomputed ``matrices`` to skip building them."""
        if matrices is None:
            matrices = self.block_matrices(weights)
        return engine.probabilities(self.amplitudes(matrices, angles))


__all__ = ["FusedCircuit"]
