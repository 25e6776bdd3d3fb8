"""Readout error: every measured qubit's bit flipped independently with probability r (symmetric)."""

from __future__ import annotations

import torch
from torch import Tensor


def flip_bits(probs: Tensor, r: float, n: int) -> Tensor:
    """Outcome probabilities (..., 2**n) after each of the n bits flips with probability ``r``.

    The per-qubit confusion matrix [[1 - r, r], [r, 1 - r]] applied along every qubit's axis; a
    Pauli-Z product over w qubits is scaled by (1 - 2r)**w. Differentiable; ``r`` = 0 returns ``probs``.
    """
    if not 0.0 <= r <= 0.5:
        raise ValueError(f"readout error must be in [0, 0.5], got {r}")
    if r == 0.0:
        return probs
    lead = probs.shape[:-1]
    out = probs.reshape(*lead, *([2] * n))
    for axis in range(len(lead), len(lead) + n):
        out = (1.0 - r) * out + r * torch.flip(out, dims=(axis,))
    return out.reshape(probs.shape)


__all__ = ["flip_bits"]
