"""Parameter-shift gradients (Eq. param-shift) as a torch.autograd.Function.

Every trainable angle of the ansatz enters exactly one gate:
* U3(t, p, l) = P(p) RY(t) P(l): each angle generates a rotation with eigenvalues +-1/2 (up to a
  global phase), so the two-term rule  df/da = [f(a + pi/2) - f(a - pi/2)] / 2  is exact.
* CU3(t, p, l) = CP(p) CRY(t) CP(l): CP(a) = diag(1, 1, 1, e^{ia}) is, up to a global phase, generated
  by eigenvalues +-1/2 (two-term rule); CRY(t)'s generator |1><1| (x) Y/2 has eigenvalues {0, +-1/2},
  so two frequencies and the four-term rule
      df/dt = c+ [f(t + pi/2) - f(t - pi/2)] - c- [f(t + 3pi/2) - f(t - 3pi/2)],
      c+- = (sqrt(2) +- 1) / (4 sqrt(2))
  (Anselmetti et al. 2021; PennyLane's CRX/CRY/CRZ recipe) is exact.
The paper's Eq. (param-shift) omits the factor 1/2 of the two-term rule; see docs/quantum.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import Tensor

from qmacn_ros.quantum.circuit import Ansatz

TWO_TERM = ((math.pi / 2, 0.5), (-math.pi / 2, -0.5))
_CP = (math.sqrt(2) + 1) / (4 * math.sqrt(2))
_CM = (math.sqrt(2) - 1) / (4 * math.sqrt(2))
FOUR_TERM = ((math.pi / 2, _CP), (-math.pi / 2, -_CP), (3 * math.pi / 2, -_CM), (-3 * math.pi / 2, _CM))

Evaluate = Callable[[Tensor, Tensor], Tensor]
Gradient = Callable[[Tensor, Tensor, Tensor], Tensor]


def shift_rules(ansatz: Ansatz) -> list[tuple[tuple[float, float], ...]]:
    """The (shift, coefficient) recipe of every flat weight index, in weight order."""
    blocks, rows, _ = ansatz.weight_shape
    rules = []
    for _k in range(blocks):
        for r in range(rows):
            is_cu3 = r >= ansatz.qubits
            rules.extend([FOUR_TERM if is_cu3 else TWO_TERM, TWO_TERM, TWO_TERM])
    return rules


class ShiftPlan:
    """All shifted parameter sets of one ansatz with their coefficients, ordered by weight index."""

    def __init__(self, ansatz: Ansatz) -> None:
        rules = shift_rules(ansatz)
        self.n_params = len(rules)
        index, shift, coef = [], [], []
        for i, rule in enumerate(rules):
            for s, c in rule:
                index.append(i)
                shift.append(s)
                coef.append(c)
        self.index = torch.tensor(index)
        self.shift = torch.tensor(shift, dtype=torch.float64)
        self.coef = torch.tensor(coef, dtype=torch.float64)
        blocks, rows, _ = ansatz.weight_shape
        block_of = (self.index // (rows * 3)).tolist()
        #: [start, stop) of the sets that shift block k
        self.block_range = [
            (block_of.index(k), len(block_of) - block_of[::-1].index(k)) for k in range(blocks)
        ]

    def __len__(self) -> int:
        return len(self.index)

    def shifted(self, weights: Tensor, start: int, stop: int) -> Tensor:
        """Weights (stop - start, *shape) with set s shifted in its one entry."""
        flat = weights.detach().reshape(1, -1).repeat(stop - start, 1)
        rows = torch.arange(stop - start)
        flat[rows, self.index[start:stop]] += self.shift[start:stop].to(flat.dtype)
        return flat.reshape(stop - start, *weights.shape)

    def accumulate(self, grad: Tensor, start: int, stop: int, contracted: Tensor) -> None:
        """grad[i] += coef_s * contracted_s for the sets start..stop of parameter i."""
        grad.index_add_(0, self.index[start:stop], contracted.to(torch.float64) * self.coef[start:stop])


def parameter_shift_grad(
    weights: Tensor, angles: Tensor, grad_out: Tensor, evaluate: Evaluate, plan: ShiftPlan, chunk: int
) -> Tensor:
    """sum_{b,o} grad_out[b,o] * d E[b,o] / d w from full evaluations of every shifted circuit.

    ``evaluate(weights (S, *shape), angles) -> (S, B, O)``; used for the noisy (density-matrix)
    networks, where no circuit structure is exploited.
    """
    grad = torch.zeros(plan.n_params, dtype=torch.float64)
    g = grad_out.to(torch.float64)
    for start in range(0, len(plan), chunk):
        stop = min(start + chunk, len(plan))
        values = evaluate(plan.shifted(weights, start, stop), angles).to(torch.float64)  # (s, B, O)
        plan.accumulate(grad, start, stop, (values * g).sum(dim=(-1, -2)))
    return grad.to(weights.dtype).reshape(weights.shape)


class ParameterShift(torch.autograd.Function):
    """E = forward(weights, angles); backward = gradient(weights, angles, grad_out) (shift rules).

    ``angles`` get no gradient (they are data).
    """

    @staticmethod
    def forward(ctx, weights: Tensor, angles: Tensor, forward: Evaluate, gradient: Gradient):  # type: ignore[override]
        ctx.save_for_backward(weights, angles)
        ctx.gradient = gradient
        return forward(weights, angles)

    @staticmethod
    def backward(ctx, grad_out: Tensor):  # type: ignore[override]
        weights, angles = ctx.saved_tensors
        with torch.no_grad():
            grad = ctx.gradient(weights, angles, grad_out)
        return grad, None, None, None


__all__ = ["FOUR_TERM", "TWO_TERM", "ParameterShift", "ShiftPlan", "parameter_shift_grad", "shift_rules"]
