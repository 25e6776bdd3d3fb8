"""Classical MLP actor and critic for CMARL, with the same interface as the quantum networks.

ReLU hidden layers (paper Table "Experimental setup": activation ReLU), linear output: the actor
returns logits (softmax outside, as for QuantumActor), the critic a value per row.
"""

from __future__ import annotations

import itertools

import torch
from torch import nn


def mlp_parameter_count(input_dim: int, output_dim: int, hidden: int, layers: int) -> int:
    """Number of weights and biases of an MLP input -> hidden (x layers) -> output."""
    widths = [input_dim] + [hidden] * layers + [output_dim]
    return sum(a * b + b for a, b in itertools.pairwise(widths))


def matched_hidden(input_dim: int, output_dim: int, target: int, layers: int = 1) -> int:
    """Smallest hidden width >= 1 whose MLP parameter count is closest to ``target`` (ties: smaller)."""
    best, best_gap = 1, abs(mlp_parameter_count(input_dim, output_dim, 1, layers) - target)
    hidden = 1
    while mlp_parameter_count(input_dim, output_dim, hidden, layers) < target:
        hidden += 1
        gap = abs(mlp_parameter_count(input_dim, output_dim, hidden, layers) - target)
        if gap < best_gap:
            best, best_gap = hidden, gap
    return best


class _MLP(nn.Module):
    def __init__(self, kind: str, input_dim: int, output_dim: int, hidden: int, layers: int) -> None:
        super().__init__()
        if min(input_dim, output_dim, hidden, layers) < 1:
            raise ValueError("input_dim, output_dim, hidden and layers must all be >= 1")
        self.kind, self.input_dim, self.output_dim = kind, input_dim, output_dim
        self.hidden, self.layers = hidden, layers
        modules: list[nn.Module] = []
        width = input_dim
        for _ in range(layers):
            modules += [nn.Linear(width, hidden), nn.ReLU()]
            width = hidden
        modules.append(nn.Linear(width, output_dim))
        self.net = nn.Sequential(*modules)

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def get_flat_parameters(self) -> torch.Tensor:
        return torch.cat([p.detach().reshape(-1) for p in self.parameters()]).to(torch.float32)

    def set_flat_parameters(self, vector: torch.Tensor) -> None:
        vector = torch.as_tensor(vector, dtype=torch.float32).reshape(-1)
        if vector.numel() != self.num_parameters():
            raise ValueError(f"expected {self.num_parameters()} parameters, got {vector.numel()}")
        offset = 0
        with torch.no_grad():
            for p in self.parameters():
                p.copy_(vector[offset:offset + p.numel()].view_as(p))
                offset += p.numel()

    def architecture(self) -> str:
        return (f"{self.kind}:hidden={self.hidden},layers={self.layers},"
                f"in={self.input_dim},out={self.output_dim}")


class ClassicalActor(_MLP):
    """pi_theta_m(a | o_m) = softmax(MLP(o_m)); forward returns the logits (B, n_actions)."""

    def __init__(self, input_dim: int, n_actions: int, hidden: int, layers: int = 1) -> None:
        super().__init__("mlp-actor", input_dim, n_actions, hidden, layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.readout(self.net(x))

    def readout(self, h: torch.Tensor) -> torch.Tensor:
        """Logits from the last layer's output (..., n_actions)."""
        return h


class BoundedClassicalActor(ClassicalActor):
    """A control: logits beta * tanh(MLP(o_m)) lie in [-beta, beta] like the quantum actor's beta_a <O_a>."""

    def __init__(self, input_dim: int, n_actions: int, hidden: int, beta: float, layers: int = 1) -> None:
        super().__init__(input_dim, n_actions, hidden, layers)
        self.kind, self.beta = "mlp-bounded-actor", float(beta)

    def readout(self, h: torch.Tensor) -> torch.Tensor:
        return self.beta * torch.tanh(h)

    def architecture(self) -> str:
        return f"{super().architecture()},beta={self.beta:g}"


class ClassicalCritic(_MLP):
    """V_phi(s): forward returns the values (B,)."""

    def __init__(self, input_dim: int, hidden: int, layers: int = 1) -> None:
        super().__init__("mlp-critic", input_dim, 1, hidden, layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.readout(self.net(x))

    def readout(self, h: torch.Tensor) -> torch.Tensor:
        """Values from the last layer's output (..., 1)."""
        return h.squeeze(-1)


class ConstantCritic(nn.Module):
    """A control: V(s) = b, one learned constant (a baseline that ignores the state)."""

    kind = "constant-critic"

    def __init__(self, input_dim: int) -> None:
        super().__init__()
        self.input_dim = input_dim
        self.value = nn.Parameter(torch.zeros(()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.value.expand(x.shape[:-1])

    def num_parameters(self) -> int:
        return 1

    def get_flat_parameters(self) -> torch.Tensor:
        return self.value.detach().reshape(1).to(torch.float32).clone()

    def set_flat_parameters(self, vector: torch.Tensor) -> None:
        vector = torch.as_tensor(vector, dtype=torch.float32).reshape(-1)
        if vector.numel() != 1:
            raise ValueError(f"expected 1 parameter, got {vector.numel()}")
        with torch.no_grad():
            self.value.copy_(vector[0])

    def architecture(self) -> str:
        return f"{self.kind}:in={self.input_dim}"


class MLPStack:
    """S same-shape MLPs evaluated as one batch: inputs (S, B, in), network s reading x[s].

    Each layer is one batched product with the networks' stacked weights (S, out, in); autograd flows
    back into every network's own parameters, so each keeps its own optimizer. Returns what the
    networks' forward returns, stacked: logits (S, B, A) or values (S, B).
    """

    def __init__(self, nets: list[_MLP]) -> None:
        if not nets:
            raise ValueError("MLPStack needs at least one network")
        if len({(type(n), n.architecture()) for n in nets}) != 1:
            raise ValueError("networks of a stack must share type and architecture")
        self.nets = list(nets)
        self.first = nets[0]
        self._linears = [[m for m in n.net if isinstance(m, nn.Linear)] for n in self.nets]

    def __len__(self) -> int:
        return len(self.nets)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        h = torch.as_tensor(x, dtype=torch.float32)
        if h.dim() != 3 or h.shape[0] != len(self.nets) or h.shape[2] != self.first.input_dim:
            raise ValueError(f"{self.first.kind} stack expects inputs of shape ({len(self.nets)}, B, "
                             f"{self.first.input_dim}), got {tuple(h.shape)}")
        depth = len(self._linears[0])
        for i in range(depth):
            weight = torch.stack([layers[i].weight for layers in self._linears])  # (S, out, in)
            bias = torch.stack([layers[i].bias for layers in self._linears])      # (S, out)
            h = torch.baddbmm(bias.unsqueeze(1), h, weight.transpose(1, 2))
            if i < depth - 1:
                h = torch.relu(h)
        return self.first.readout(h)
