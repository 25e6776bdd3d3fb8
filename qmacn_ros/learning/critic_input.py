"""What the centralized critic reads (``training.critic_input``; docs/training.md "Critic input").

``full`` (the paper's, the default): the normalised global state s = [c_mn, q_mn] (2 M N values), so a
re-uploading critic has ceil(2 M N / q) blocks per layer: its depth and parameter count grow with the
users N. ``uav_summary``: per UAV m a fixed-size summary of its row of s,

    [ mean_n q_mn,  h_m1 .. h_mH ],   h_mb = (1 / N) #{n : c_mn = 1, q_mn in bin b of [0, 1]}

(``training.critic_summary_bins`` = H equal-width bins of the normalised quality; a q of exactly 1 falls
in the last bin), M (1 + H) values in all: constant in N and invariant to the order of the users. The
mean quality is UAV m's share of the reward's sum_n c_mn q_mn (Eq. reward) divided by N; the bins say
how many users it serves and how well (their sum is its served fraction). Computed in torch from the
state the replay buffer holds, so the env, the buffer and the fleet's messages do not change.
"""

from __future__ import annotations

from typing import Literal

import torch
from torch import Tensor, nn

CriticInput = Literal["full", "uav_summary"]


class UavSummary:
    """The ``uav_summary`` map from states (..., 2 M N) to (..., M (1 + H)) float32 (module docstring)."""

    def __init__(self, n_uavs: int, state_dim: int, bins: int) -> None:
        if n_uavs < 1 or bins < 1 or state_dim < 2 * n_uavs or state_dim % (2 * n_uavs):
            raise ValueError(f"uav_summary: state_dim {state_dim} is not 2 M N for M = {n_uavs} "
                             f"(or bins {bins} < 1)")
        self.n_uavs, self.state_dim, self.bins = n_uavs, state_dim, bins
        self.n_users = state_dim // (2 * n_uavs)
        self.output_dim = n_uavs * (1 + bins)

    def __call__(self, state: Tensor) -> Tensor:
        state = torch.as_tensor(state, dtype=torch.float32)
        if state.shape[-1] != self.state_dim:
            raise ValueError(f"uav_summary expects states (..., {self.state_dim}), got {tuple(state.shape)}")
        lead, m, n, h = state.shape[:-1], self.n_uavs, self.n_users, self.bins
        c = state[..., : m * n].reshape(*lead, m, n)
        q = state[..., m * n:].reshape(*lead, m, n)
        index = (q * h).floor().clamp(0, h - 1).long()
        counts = torch.zeros(*lead, m, h, dtype=torch.float32)
        counts.scatter_add_(-1, index, (c > 0.5).to(torch.float32))
        features = torch.cat([q.mean(dim=-1, keepdim=True), counts / n], dim=-1)  # (..., M, 1 + H)
        return features.reshape(*lead, self.output_dim)

    def describe(self) -> str:
        return f"uav_summary(bins={self.bins})"


class SummarizedCritic(nn.Module):
    """A critic that reads the summary of the state: ``forward(s) = critic(summary(s))``."""

    def __init__(self, critic: nn.Module, summary: UavSummary) -> None:
        super().__init__()
        if critic.input_dim != summary.output_dim:
            raise ValueError(f"critic reads {critic.input_dim} values, the summary gives "
                             f"{summary.output_dim}")
        self.critic, self.summary = critic, summary
        self.kind = critic.kind
        self.input_dim = summary.state_dim

    def forward(self, state: Tensor) -> Tensor:
        """Values (B,) for global states (B, 2 M N)."""
        return self.critic(self.summary(state))

    def num_parameters(self) -> int:
        return self.critic.num_parameters()

    def get_flat_parameters(self) -> Tensor:
        return self.critic.get_flat_parameters()

    def set_flat_parameters(self, values: Tensor) -> None:
        self.critic.set_flat_parameters(values)

    def architecture(self) -> str:
        return f"{self.critic.architecture()},critic_input={self.summary.describe()}"


def critic_input_dim(critic_input: CriticInput, n_uavs: int, state_dim: int, bins: int) -> int:
    """How many values the critic network itself reads."""
    return state_dim if critic_input == "full" else UavSummary(n_uavs, state_dim, bins).output_dim


__all__ = ["CriticInput", "SummarizedCritic", "UavSummary", "critic_input_dim"]
