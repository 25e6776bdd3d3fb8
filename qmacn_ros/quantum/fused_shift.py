"""Parameter-shift gradients on the fused circuit, reusing everything the shifts leave unchanged.

A shift changes one angle, so only its block's matrix M_k. With the forward states
in_k = phi_{k-1} * D_k (before block k) kept, a shifted circuit is in_k @ M_k' followed by the
unchanged blocks k+1..K-1. The backward needs, per shifted set s, only the contraction
r_s = sum_{b,o} g[b,o] E_s[b,o] = sum_b <phi_s,b| A_k,b |phi_s,b>, where phi_s = in_k @ M_k' and
A_k,b = W^dagger diag(g_b @ table^T) W is the upstream-weighted observable pulled back through the
unchanged suffix W (per sample, d x d; A_{k-1} = W_k^dagger A_k W_k with W_k = M_k^T diag(D_k)).
Each r_s is still the exact expectation of the shifted circuit, contracted with g; only the order
of the products differs from simulating every shifted circuit to its end. With shots the shifted
circuits are run to their end (from in_k) and sampled, as hardware would.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from qmacn_ros.quantum import shots as shot_sampling
from qmacn_ros.quantum.fused import FusedCircuit
from qmacn_ros.quantum.param_shift import ShiftPlan

#: amplitudes simulated together per chunk of shifted sets (memory bound)
_CHUNK_AMPLITUDES = 1 << 22


def _forward_inputs(fc: FusedCircuit, matrices: Tensor, phases: Tensor) -> list[Tensor]:
    chunks = fc.ansatz.chunks
    b = phases.shape[0]
    phi = torch.full((b, fc.dim), 1.0 / math.sqrt(fc.dim), dtype=fc.dtype)
    ins = []
    for k in range(matrices.shape[0]):
        x = phi * phases[:, k % chunks, :]
        ins.append(x)
        phi = x @ matrices[k]
    return ins


def fused_shift_grad(
    fc: FusedCircuit, plan: ShiftPlan, weights: Tensor, angles: Tensor, grad_out: Tensor, shots: int = 0
) -> Tensor:
    """d/dw of sum(grad_out * E) by the shift rules, E = expectations (B, O) of the fused circuit."""
    w = weights.detach().to(fc.real_dtype)
    matrices = fc.block_matrices(w)
    phases = fc.phases(angles)
    ins = _forward_inputs(fc, matrices, phases)
    chunks, n_blocks = fc.ansatz.chunks, matrices.shape[0]
    g = grad_out.to(fc.real_dtype)
    grad = torch.zeros(plan.n_params, dtype=torch.float64)
    if shots == 0:
        a = torch.diag_embed((g @ fc.table.T).to(fc.dtype))  # (B, d, d), A_{K-1}
    per_set = ins[0].numel()
    for k in range(n_blocks - 1, -1, -1):
        first, last = plan.block_range[k]
        step = max(1, _CHUNK_AMPLITUDES // per_set)
        for start in range(first, last, step):
            stop = min(start + step, last)
            wk = plan.shifted(w, start, stop)[:, k : k + 1]
            mk = fc.block_matrices(wk, slice(k, k + 1))[:, 0]  # (s, d, d)
            phi = ins[k] @ mk  # (s, B, d)
            if shots == 0:
                r = torch.einsum("sbi,bij,sbj->s", phi.conj(), a, phi).real
            else:
                for j in range(k + 1, n_blocks):
                    phi = (phi * phases[:, j % chunks, :]) @ matrices[j]
                probs = phi.real.square() + phi.imag.square()
                r = (shot_sampling.estimate(probs, fc.table, shots) * g).sum(dim=(-1, -2))
            plan.accumulate(grad, start, stop, r)
        if shots == 0 and k > 0:
            # A_{k-1} = diag(conj D_k) conj(M_k) A_k M_k^T diag(D_k)
            t = matrices[k].conj() @ a @ matrices[k].transpose(0, 1)
            d_k = phases[:, k % chunks, :]
            a = d_k.conj()[:, :, None] * t * d_k[:, None, :]
    return grad.to(weights.dtype).reshape(weights.shape)


__all__ = ["fused_shift_grad"]
