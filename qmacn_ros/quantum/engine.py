"""Batched statevector and density-matrix simulation in torch (gate by gate).

A state of n qubits is a complex tensor (*lead, 2**n); qubit 0 is the most significant bit of the
basis index (PennyLane's convention). A gate matrix may carry the same leading dimensions as the
state (per-sample angles) or none (shared angles). Everything is differentiable by autograd.
"""

from __future__ import annotations

import torch
from torch import Tensor


def apply_gate(state: Tensor, mat: Tensor, wires: tuple[int, ...], n: int) -> Tensor:
    """Apply a 1- or 2-qubit matrix (*mlead, 2**k, 2**k) to ``wires`` of ``state`` (*lead, 2**n).

    ``mlead`` (possibly empty) must broadcast against the first ``len(mlead)`` dims of ``lead``:
    shared gates have none, per-sample gates carry the batch dims. The gate's qubit axes are moved
    right behind those dims so that the work is one (batched) matrix product with wide columns.
    """
    k = len(wires)
    lead = state.shape[:-1]
    nl, ml = len(lead), mat.dim() - 2
    full = state.reshape(*lead, *([2] * n))
    axes = [nl + w for w in wires]
    front = list(range(ml, ml + k))
    moved = full.movedim(axes, front)
    shape = moved.shape
    out = mat @ moved.reshape(*shape[:ml], 2**k, -1)
    return out.reshape(shape).movedim(front, axes).reshape(*lead, 2**n)


def apply_gate_dm(rho: Tensor, mat: Tensor, wires: tuple[int, ...], n: int) -> Tensor:
    """rho -> U rho U^dagger for a density matrix (*lead, 2**n, 2**n)."""
    left = apply_gate(rho.transpose(-1, -2), mat, wires, n).transpose(-1, -2)  # U rho
    return apply_gate(left.conj(), mat, wires, n).conj().resolve_conj()  # conj(conj(A) U^T) = A U^dagger


def apply_channel_dm(rho: Tensor, kraus: list[Tensor], wire: int, n: int) -> Tensor:
    """rho -> sum_i K_i rho K_i^dagger for single-qubit Kraus operators on ``wire``."""
    return sum(apply_gate_dm(rho, k, (wire,), n) for k in kraus)


def z_signs(n: int, dtype: torch.dtype = torch.float32) -> Tensor:
    """(n, 2**n): +1 where qubit j of basis state b is 0, -1 where it is 1."""
    b = torch.arange(2**n)
    bits = (b.unsqueeze(0) >> torch.arange(n - 1, -1, -1).unsqueeze(1)) & 1
    return (1 - 2 * bits).to(dtype)


def z_product_table(n: int, observables: list[tuple[int, ...]], dtype: torch.dtype) -> Tensor:
    """(2**n, n_obs): eigenvalue (+1/-1) of each Pauli-Z product on each basis state."""
    signs = z_signs(n, dtype)
    cols = [torch.prod(signs[list(w)], dim=0) for w in observables]
    return torch.stack(cols, dim=1)


def probabilities(state: Tensor) -> Tensor:
    """|amplitude|^2 of a statevector (*lead, 2**n)."""
    return state.real.square() + state.imag.square()


def expval_z(state: Tensor, observables: list[tuple[int, ...]], n: int) -> Tensor:
    """<Z_w1 Z_w2 ...> for each wire tuple: (*lead, n_obs) real."""
    p = probabilities(state)
    return p @ z_product_table(n, observables, p.dtype)


def zero_state(lead: tuple[int, ...], n: int, dtype: torch.dtype) -> Tensor:
    """|0...0> with leading dimensions ``lead``."""
    s = torch.zeros(*lead, 2**n, dtype=dtype)
    s[..., 0] = 1
    return s


__all__ = [
    "apply_channel_dm",
    "apply_gate",
    "apply_gate_dm",
    "expval_z",
    "probabilities",
    "z_product_table",
    "z_signs",
    "zero_state",
]
