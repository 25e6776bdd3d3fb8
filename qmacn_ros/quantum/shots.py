"""Finite-shot estimation of Pauli-Z-product expectations from sampled bitstrings."""

from __future__ import annotations

import torch
from torch import Tensor


def sample_counts(probs: Tensor, shots: int, generator: torch.Generator | None = None) -> Tensor:
    """Counts (*lead, 2^q) of ``shots`` basis states drawn from ``probs`` (*lead, 2^q) per row."""
    lead, d = probs.shape[:-1], probs.shape[-1]
    p = probs.detach().reshape(-1, d).clamp_min(0.0)
    idx = torch.multinomial(p, shots, replacement=True, generator=generator)
    ones = torch.ones_like(idx, dtype=p.dtype)
    counts = torch.zeros(p.shape[0], d, dtype=p.dtype).scatter_add_(1, idx, ones)
    return counts.reshape(*lead, d)


def estimate(probs: Tensor, table: Tensor, shots: int, generator: torch.Generator | None = None) -> Tensor:
    """Unbiased shot estimate (*lead, n_obs) of probs @ table: the mean eigenvalue over the samples.

    Its variance is (1 - <O>^2) / shots for a +-1-valued observable.
    """
    return sample_counts(probs, shots, generator) @ table.to(probs.dtype) / shots


__all__ = ["estimate", "sample_counts"]
