"""Every seed derivation of the project, in one place.

* :func:`derive_seed` gives the independent random streams of an offline run, ``derive_seed(seed, tag,
  index)`` with the tags below (episodes, epsilon-greedy actions, mini-batch sampling, evaluation).
* :func:`network_seed` gives the torch seed of network ``index`` of a fleet (actor m: index m, the
  critic: index M), so that the learner node, the agents and the offline trainer build the same
  initial networks from the same run seed; :func:`seeded` applies it without touching the global torch
  RNG.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch

# Tags of the independent random streams of a run (derive_seed(seed, tag, index)).
TRAIN_EPISODE, ACTION, UPDATE, EVAL_EPISODE, EVAL_ACTION = 1, 2, 3, 4, 5
_NETWORK_TAG = 0x51AC


def derive_seed(*key: int) -> int:
    """A 63-bit seed that is a pure function of the integers ``key``."""
    return int(np.random.SeedSequence([int(k) for k in key]).generate_state(2, np.uint64)[0] >> np.uint64(1))


def network_seed(seed: int, index: int) -> int:
    """The torch seed of network ``index`` (actor m = m, critic = M) of the run ``seed``."""
    state = np.random.SeedSequence((int(seed), int(index), _NETWORK_TAG)).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


@contextmanager
def seeded(torch_seed: int) -> Iterator[None]:
    """Run the block on torch's CPU RNG seeded with ``torch_seed``; the global RNG state is restored."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(torch_seed)
        yield


__all__ = ["ACTION", "EVAL_ACTION", "EVAL_EPISODE", "TRAIN_EPISODE", "UPDATE", "derive_seed", "network_seed",
           "seeded"]
