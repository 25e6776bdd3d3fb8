"""Many quantum networks of one shape evaluated as one batch (independent runs trained together).

``QuantumStack(nets)`` holds S networks with the same ansatz (the actors or critics of S runs, or all
R x M actors of R runs). ``stack(x)`` with inputs (S, B, input_dim), network s reading x[s], returns
what ``torch.stack([nets[s](x[s]) for s])`` returns, but the noise-free circuits of all S
networks are simulated in one call of the networks' simulator: the native kernel (gate matrices of
the stacked weights (S, K, rows, 3), every run's samples in its own tiles) or the fused torch engine
(block matrices built together, every block one batched product (S, B, 2^q) @ (S, 2^q, 2^q)). Autograd
flows back into each network's own ``weights``, so each network keeps its own optimizer.

Noise (density matrices), shots and the parameter-shift backward are evaluated network by network
with each network's own forward (the same numbers as alone; not batched).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from qmacn_ros.quantum.networks import QuantumNetwork, detach_prepared


class QuantumStack:
    """S same-shape quantum networks, forward as one batch (see the module docstring)."""

    def __init__(self, nets: Sequence[QuantumNetwork]) -> None:
        if not nets:
            raise ValueError("QuantumStack needs at least one network")
        shapes = {n.architecture() for n in nets}
        configs = {n.config for n in nets}
        if len(shapes) != 1 or len(configs) != 1:
            raise ValueError(f"networks of a stack must share architecture and config, got {sorted(shapes)}")
        self.nets = list(nets)
        self.first = nets[0]
        self._key: tuple | None = None
        self._prepared: Tensor | tuple[Tensor, Tensor] | None = None

    def __len__(self) -> int:
        return len(self.nets)

    @property
    def batched(self) -> bool:
        """Whether the S circuits are simulated in one call (noise-free, exact, autograd)."""
        n = self.first
        if n.simulator is None or n.config.noisy or n.config.shots or n.config.readout_error:
            return False
        return not (n.config.gradient == "parameter_shift" and torch.is_grad_enabled())

    def _weights_key(self) -> tuple:
        return tuple(n._weights_key() for n in self.nets)

    def prepared(self) -> Tensor | tuple[Tensor, Tensor]:
        """The simulator's prepared weights of all S networks (block or gate matrices), without
        autograd (cached while they hold)."""
        key = self._weights_key()
        if self._prepared is None or self._key != key:
            with torch.no_grad():
                weights = torch.stack([n.weights.detach() for n in self.nets])
                self._prepared, self._key = self.first.simulator.prepare(weights), key
        return self._prepared

    def _angles(self, x: Tensor) -> Tensor:
        s, b, width = x.shape
        a = self.first.ansatz
        angles = a.chunked_angles(x.reshape(s * b, width), self.first.config.input_scale)
        return angles.reshape(s, b, a.chunks, a.qubits).to(self.first.real_dtype)

    def expectations(self, x: Tensor) -> Tensor:
        """<O> (S, B, n_outputs) float32 for inputs (S, B, input_dim)."""
        x = self._check(x)
        if not self.batched:
            return torch.stack([n.expectations(x[s]) for s, n in enumerate(self.nets)])
        sim = self.first.simulator
        if torch.is_grad_enabled() and self.first.weights.requires_grad:
            prepared = sim.prepare(torch.stack([n.weights for n in self.nets]))
            # its detached copy serves the no-grad calls that follow with these weights (V(s'))
            self._prepared, self._key = detach_prepared(prepared), self._weights_key()
        else:
            prepared = self.prepared()
        probs = sim.probabilities(None, self._angles(x), prepared)
        return (probs @ self.first.table.to(probs.dtype)).to(torch.float32)

    def __call__(self, x: Tensor) -> Tensor:
        """What each network's forward returns, stacked: logits (S, B, A) or values (S, B)."""
        return self.first.readout(self.expectations(x))

    def _check(self, x: Tensor) -> Tensor:
        x = torch.as_tensor(x, dtype=torch.float32)
        if x.dim() != 3 or x.shape[0] != len(self.nets) or x.shape[2] != self.first.input_dim:
            raise ValueError(f"{self.first.kind} stack expects inputs of shape ({len(self.nets)}, B, "
                             f"{self.first.input_dim}), got {tuple(x.shape)}")
        if not torch.isfinite(x).all():
            raise ValueError(f"{self.first.kind} input contains NaN or infinite values")
        return x


__all__ = ["QuantumStack"]
