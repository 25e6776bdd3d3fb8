"""One agent's action choice: ``qmacn_ros.learning.ctde.act`` for one actor, plus what a Move reports.

The agent node needs the action, the policy pi(a | o_m) it came from and whether it was explored;
``act`` returns only the action. :func:`choose` draws the RNG numbers in the same order as ``act``
(explore uniform, sampling uniform, random action), so for the same RNG state both give the same action
(tested), and the fleet's agents behave like the offline trainer's actors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from qmacn_ros.quantum import QuantumActor


@dataclass(frozen=True)
class Choice:
    action: int
    probabilities: np.ndarray  # (n_actions,) float64, softmax of the actor's logits
    explored: bool


def choose(actor: torch.nn.Module, x: np.ndarray, epsilon: float, rng: np.random.Generator,
           selection: str = "argmax") -> Choice:
    """Epsilon-greedy action of ``actor`` for one normalised observation ``x`` (obs_dim,)."""
    if selection not in ("argmax", "sample"):
        raise ValueError(f"selection: must be 'argmax' or 'sample', got {selection!r}")
    # scalar draws: the same stream as act's (B, M) = (1, 1) arrays (tested), without the array overhead
    explore_u = rng.random()
    sample_u = rng.random()
    if isinstance(actor, QuantumActor):
        probs = actor.action_probabilities(x)  # numpy fast path where it applies (docs/fleet.md)
    else:
        with torch.inference_mode():
            logits = actor(torch.as_tensor(np.asarray(x, dtype=np.float32)).reshape(1, -1))
            probs = torch.softmax(logits, dim=-1).double().numpy()[0]  # pi_theta_m = softmax(Q), section 5-B
    random_action = int(rng.integers(0, probs.size))
    if selection == "argmax":
        chosen = int(probs.argmax())  # "the action with the most significant probability"
    else:
        cdf = np.cumsum(probs)
        chosen = int(min((cdf < sample_u * cdf[-1]).sum(), probs.size - 1))
    explored = bool(explore_u < epsilon)
    return Choice(action=random_action if explored else chosen, probabilities=probs, explored=explored)
