"""One stack type for the quantum and the classical networks of many runs (see quantum/stacked.py)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from qmacn_ros.learning.classical import ClassicalActor, ClassicalCritic, MLPStack
from qmacn_ros.learning.critic_input import SummarizedCritic
from qmacn_ros.quantum.networks import QuantumNetwork
from qmacn_ros.quantum.stacked import QuantumStack


class LoopStack:
    """Any networks, one forward each: ``stack(x)`` = torch.stack([nets[s](x[s]) for s])."""

    def __init__(self, nets: Sequence[nn.Module]) -> None:
        self.nets = list(nets)

    def __len__(self) -> int:
        return len(self.nets)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return torch.stack([net(x[s]) for s, net in enumerate(self.nets)])


class SummaryStack:
    """Summarized critics: the stack of their inner critics, fed the summary of each state."""

    def __init__(self, nets: Sequence[SummarizedCritic]) -> None:
        self.summary = nets[0].summary
        self.inner = network_stack([n.critic for n in nets])

    def __len__(self) -> int:
        return len(self.inner)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return self.inner(self.summary(x))


NetworkStack = QuantumStack | MLPStack | LoopStack | SummaryStack


def network_stack(nets: Sequence[nn.Module]) -> NetworkStack:
    """S same-shape networks evaluated as one batch: ``stack(x (S, B, in))`` -> (S, B, ...).

    Quantum networks and the CMARL MLPs are batched; any other module is evaluated one by one.
    """
    if all(isinstance(n, SummarizedCritic) for n in nets):
        return SummaryStack(nets)  # type: ignore[arg-type]
    if all(isinstance(n, QuantumNetwork) for n in nets):
        return QuantumStack(nets)  # type: ignore[arg-type]
    if all(isinstance(n, (ClassicalActor, ClassicalCritic)) for n in nets):  # incl. the bounded actor
        return MLPStack(list(nets))  # type: ignore[arg-type]
    return LoopStack(nets)
