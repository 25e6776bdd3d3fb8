"""Hand-written backward passes of the fused simulator (fused.py), as ``torch.autograd.Function``s.

Autograd through the fused simulator records a graph of a few hundred small torch ops (per block: a
phase product and a matrix product; per block matrix: the Kronecker product and every ring gate),
and its backward spends most of its time in their bookkeeping and copies, not in arithmetic. Here:

``propagate(matrices, phases)``  the state propagation psi_k = (psi_{k-1} * D_k) @ M_k of
    :meth:`FusedCircuit.amplitudes`. The forward keeps the block inputs x_k = psi_{k-1} * D_k; the
    backward is the adjoint method: the upstream gradient g_k = dL/dpsi_k is pulled back block by
    block (g_{k-1} = (g_k @ M_k^dagger) * conj(D_k), one product and one phase per block and sample;
    run on conj(g_k) so that no conjugate of M or D is materialised), and dL/dM_k = x_k^dagger @ g_k
    for all blocks at once in one batched (real) product.
``ring_rows(rows, targets, pairs, n)``  the controlled-U3 ring applied to the row states of the block
    matrices (:meth:`FusedCircuit.block_matrices`). A CU3 on (control c, target t) changes only the
    amplitudes with c = 1: per gate a 2 x 2 update of two strided views (target 0 / 1), forward and
    backward, for all block matrices (and all stacked networks) together, with no permuted copies;
    dL/dU of each gate's 2 x 2 target matrix is four contractions of the saved gate input with the
    pulled-back gradient.

Both follow torch's convention for complex gradients (grad = dL/dRe + i dL/dIm, so for y = x @ M:
grad_x = grad_y @ M^dagger, grad_M = x^dagger @ grad_y), give the same numbers as autograd through the
plain ops to float rounding (test/test_quantum_adjoint.py), and are first-order only (no double
backward). Everything up to these (U3 and CU3 matrices from the angles, the Kronecker product of the
U3s, the constant right factor, |psi|^2 and the readout) stays in ordinary autograd.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor
from torch.autograd.function import once_differentiable


class _Propagate(torch.autograd.Function):
    @staticmethod
    def forward(ctx, matrices: Tensor, phases: Tensor) -> Tensor:
        # matrices (*S, K, d, d); phases (C, *P, B, d), chunk-major, *P broadcasting against *S
        k_blocks, chunks = matrices.shape[-3], phases.shape[0]
        lead = torch.broadcast_shapes(matrices.shape[:-3], phases.shape[1:-2])
        b, d = phases.shape[-2], phases.shape[-1]
        ins = torch.empty((k_blocks, *lead, b, d), dtype=matrices.dtype)  # x_k = psi_{k-1} * D_k
        ins[0] = phases[0] * (1.0 / math.sqrt(d))
        psi = ins[0] @ matrices[..., 0, :, :]
        for k in range(1, k_blocks):
            torch.mul(psi, phases[k % chunks], out=ins[k])
            psi = ins[k] @ matrices[..., k, :, :]
        ctx.save_for_backward(matrices, phases, ins)
        return psi

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor) -> tuple[Tensor | None, Tensor | None]:
        # run on h_k = conj(g_k), g_k = dL/dpsi_k: h_{k-1} = (h_k @ M_k^T) * D_k needs neither conj(M)
        # nor conj(D); dL/dx_k = conj(h_k @ M_k^T) and dL/dM_k = x_k^dagger g_k = conj(x_k^T h_k)
        matrices, phases, ins = ctx.saved_tensors
        need_m, need_p = ctx.needs_input_grad
        k_blocks, chunks, d = matrices.shape[-3], phases.shape[0], matrices.shape[-1]
        trans = matrices.transpose(-1, -2)
        hs = torch.empty_like(ins)
        hs[-1] = grad.conj()
        grad_ph = torch.zeros_like(phases) if need_p else None
        for k in range(k_blocks - 1, 0 if not need_p else -1, -1):
            h_in = hs[k] @ trans[..., k, :, :]  # conj(dL/dx_k)
            if k == 0:
                _add_to(grad_ph[0], h_in.conj() * (1.0 / math.sqrt(d)))
                break
            c = k % chunks
            if need_p:  # x_k = psi_{k-1} D_k, |D_k| = 1: dL/dD_k = conj(h_in x_k) D_k
                _add_to(grad_ph[c], (h_in * ins[k]).conj() * phases[c])
            torch.mul(h_in, phases[c], out=hs[k - 1])
        grad_m = None
        if need_m:
            grad_m = _transposed_products(ins, hs).conj().movedim(0, -3)  # (*lead, K, d, d)
            if grad_m.shape != matrices.shape:
                grad_m = grad_m.sum_to_size(matrices.shape)
        return grad_m, grad_ph


def _transposed_products(x: Tensor, h: Tensor) -> Tensor:
    """x^T @ h (..., d, d) for complex x, h (..., B, d), as one real product of the interleaved (re, im)
    columns (faster than the complex one here): sum_b x_i h_j = (xr hr - xi hi) + i (xr hi + xi hr)."""
    d = x.shape[-1]
    xr = torch.view_as_real(x).flatten(-2)  # (..., B, 2d): re_0, im_0, re_1, ...
    hr = torch.view_as_real(h).flatten(-2)
    p = (xr.transpose(-1, -2) @ hr).unflatten(-1, (d, 2)).unflatten(-3, (d, 2))  # (..., d, 2, d, 2)
    return torch.complex(p[..., :, 0, :, 0] - p[..., :, 1, :, 1], p[..., :, 0, :, 1] + p[..., :, 1, :, 0])


def _add_to(target: Tensor, value: Tensor) -> None:
    target += value.sum_to_size(target.shape) if value.shape != target.shape else value


def propagate(matrices: Tensor, phases: Tensor) -> Tensor:
    """Final states (*S, B, d) = what :meth:`FusedCircuit.amplitudes` computes, with the adjoint backward.

    ``matrices`` (*S, K, d, d) row-form block matrices, ``phases`` (C, *P, B, d) the per-sample
    diagonals chunk-major (:meth:`FusedCircuit.phases` with ``chunk_major``; block k uses chunk k % C).
    """
    return _Propagate.apply(matrices, phases)


def _pair_views(x: Tensor, pair: tuple[int, int], n: int) -> tuple[Tensor, Tensor]:
    """Views of the amplitudes with control = 1 and target = 0 / 1 of row states x (*L, d, 2^n)."""
    c, t = pair
    full = x.unflatten(-1, (2,) * n)
    on = full.select(c - n, 1)  # control axis dropped: the target's axis counts from the end
    axis = (t if t < c else t - 1) - (n - 1)
    return on.select(axis, 0), on.select(axis, 1)


class _RingRows(torch.autograd.Function):
    @staticmethod
    def forward(ctx, rows: Tensor, targets: Tensor, pairs: tuple, n: int) -> Tensor:
        # rows (*L, d, d): row states (gates act on the last axis); targets (*L, P, 2, 2)
        x = rows.clone()
        saved = []
        for i, pair in enumerate(pairs):
            a0, a1 = _pair_views(x, pair, n)
            x0, x1 = a0.clone(), a1.clone()
            saved += [x0, x1]
            ui = _entries(targets[..., i, :, :], x0.dim())
            a0.copy_(ui[0] * x0 + ui[1] * x1)
            a1.copy_(ui[2] * x0 + ui[3] * x1)
        ctx.save_for_backward(targets, *saved)
        ctx.pairs, ctx.n = pairs, n
        return x

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor) -> tuple[Tensor | None, Tensor | None, None, None]:
        targets, *saved = ctx.saved_tensors
        pairs, n = ctx.pairs, ctx.n
        g = grad.clone()
        grad_t = torch.empty_like(targets) if ctx.needs_input_grad[1] else None
        for i in range(len(pairs) - 1, -1, -1):
            x0, x1 = saved[2 * i], saved[2 * i + 1]
            b0, b1 = _pair_views(g, pairs[i], n)
            g0, g1 = b0.clone(), b1.clone()  # dL/d(new amplitudes)
            if grad_t is not None:  # new_a = sum_b U_ab old_b: dL/dU_ab = sum g_a conj(old_b)
                dims = tuple(range(-(n - 1), 0))  # the row axis and the other n - 2 qubits
                cx0, cx1 = x0.conj(), x1.conj()
                gt = grad_t[..., i, :, :]
                gt[..., 0, 0] = (g0 * cx0).sum(dims)
                gt[..., 0, 1] = (g0 * cx1).sum(dims)
                gt[..., 1, 0] = (g1 * cx0).sum(dims)
                gt[..., 1, 1] = (g1 * cx1).sum(dims)
            ui = _entries(targets[..., i, :, :].conj(), x0.dim())
            b0.copy_(ui[0] * g0 + ui[2] * g1)  # U^dagger
            b1.copy_(ui[1] * g0 + ui[3] * g1)
        return g, grad_t, None, None


def _entries(u: Tensor, dim: int) -> list[Tensor]:
    """u00, u01, u10, u11 of (*L, 2, 2), shaped to broadcast against (*L, ...) of ``dim`` dims."""
    flat = u.flatten(-2)
    extra = dim - flat.dim() + 1
    return [flat[..., j].reshape(*flat.shape[:-1], *([1] * extra)) for j in range(4)]


def ring_rows(rows: Tensor, targets: Tensor, pairs: tuple[tuple[int, int], ...], n: int) -> Tensor:
    """Row states (*L, d, d) after the controlled-U3 ring, with the hand-written backward.

    ``targets`` (*L, P, 2, 2) are the gates' target matrices (U3 of each ring gate's angles), applied on
    the (control, target) ``pairs`` of ``n`` qubits in that order.
    """
    return _RingRows.apply(rows, targets, pairs, n)


__all__ = ["propagate", "ring_rows"]
