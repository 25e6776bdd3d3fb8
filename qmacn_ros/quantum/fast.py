"""Single-input inference in numpy over the fused block matrices (the agents' per-step forward pass).

The same computation as :meth:`FusedCircuit.probabilities` followed by the Pauli-Z readout, for one
input and without torch: with torch's per-call dispatch a B = 1 forward pass costs ~0.15 ms, almost
all of it overhead; here it is a few small numpy operations.

    theta_c = -1/2 * input_scale * x_c @ signs                  (per chunk c: D_c = exp(i theta_c), fused.py)
    psi     = (... ((D_0 / sqrt(2^q)) @ M_0 * D_1) @ M_1 ...) @ M_{K-1}
    <O>     = |psi|^2 @ table,  logits = beta * <O>              (Eq. obs:actor)

Zero padding of the last chunk contributes nothing to theta, so the padded rows are left out of the
(input_dim, C * 2^q) matrix that maps x to all chunks' phase angles at once. Noise and shots are not
handled here (the networks fall back to their torch forward).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from qmacn_ros.quantum.circuit import Ansatz


class FastForward:
    """Expectations of one noise-free fused circuit for one input, from its block matrices."""

    def __init__(self, ansatz: Ansatz, input_scale: float, signs: Tensor, table: Tensor,
                 matrices: Tensor) -> None:
        """``signs`` (q, 2^q), ``table`` (2^q, n_obs), row-form ``matrices`` (K, 2^q, 2^q) (FusedCircuit)."""
        complex_dtype = np.complex128 if matrices.dtype == torch.complex128 else np.complex64
        self.real_dtype = np.float64 if complex_dtype == np.complex128 else np.float32
        q, d, chunks = ansatz.qubits, 2**ansatz.qubits, ansatz.chunks
        s = signs.detach().cpu().numpy().astype(np.float64)
        angle_map = np.zeros((chunks * q, chunks, d))
        for c in range(chunks):
            angle_map[c * q:(c + 1) * q, c, :] = -0.5 * input_scale * s
        self._angle_map = angle_map.reshape(chunks * q, chunks * d)[:ansatz.input_dim].astype(self.real_dtype)
        self._table = table.detach().cpu().numpy().astype(self.real_dtype)
        m = matrices.detach().resolve_conj().cpu().numpy().astype(complex_dtype)
        m[0] *= 1.0 / math.sqrt(d)  # the uniform start vector's norm
        self._blocks = [np.ascontiguousarray(m[k]) for k in range(m.shape[0])]
        self._chunk_of = [k % chunks for k in range(1, m.shape[0])]
        self._chunks, self._dim = chunks, d

    def expectations(self, x: np.ndarray) -> np.ndarray:
        """<O_i> (n_obs,) for one input ``x`` (input_dim,) (real dtype of the circuit's precision)."""
        theta = np.asarray(x, dtype=self.real_dtype) @ self._angle_map
        phases = np.exp(theta * 1j).reshape(self._chunks, self._dim)
        blocks = self._blocks
        psi = phases[0] @ blocks[0]
        for k, c in enumerate(self._chunk_of, start=1):
            psi = (psi * phases[c]) @ blocks[k]
        probs = np.square(np.abs(psi))
        return probs @ self._table


def softmax(logits: np.ndarray) -> np.ndarray:
    """softmax of a 1-D array of logits, float64."""
    z = np.asarray(logits, dtype=np.float64)
    e = np.exp(z - z.max())
    return e / e.sum()


__all__ = ["FastForward", "softmax"]
