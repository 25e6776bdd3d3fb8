"""PettingZoo ``ParallelEnv`` adapter of one episode (B = 1) of :class:`MobileAccessEnv`.

Agents ``uav_0 .. uav_{M-1}``; observations are the *normalised* o_m (float32, see normalize.py),
actions ``Discrete(5)``; every live agent receives the shared team reward. A UAV whose battery is
empty is terminated (removed from ``agents``); all agents are truncated at the time limit.
``state()`` is the normalised global state s.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.mobile_access import MobileAccessEnv, StepOutput
from qmacn_ros.env.normalize import normalize_observations, normalize_state


class MobileAccessParallelEnv(ParallelEnv):
    """One mobile-access episode as a PettingZoo parallel environment."""

    metadata: ClassVar[dict] = {"name": "qmacn_mobile_access_v0", "render_modes": []}

    def __init__(self, config: EnvConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else EnvConfig()
        self._env = MobileAccessEnv(self.config, batch_size=1, seed=seed)
        self.possible_agents = [f"uav_{m}" for m in range(self._env.n_uavs)]
        self.agents: list[str] = []
        self.render_mode = None
        self._last: StepOutput | None = None
        low = np.full(self._env.obs_dim, -1.0, dtype=np.float32)
        high = np.ones(self._env.obs_dim, dtype=np.float32)
        high[:2] = 2.0  # GPS-reported positions are clipped to [-1, 2] map lengths
        self._obs_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        self._obs_low, self._obs_high = low, high
        # One space object per agent for the env's lifetime (the API requires the same object each call).
        n = self._env.n_actions
        self._action_spaces = {a: gymnasium.spaces.Discrete(n) for a in self.possible_agents}

    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> gymnasium.spaces.Discrete:
        return self._action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        self._last = self._env.reset(seed=seed)
        self.agents = list(self.possible_agents)
        return self._observations(), {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("no live agents: call reset()")
        joint = np.zeros((1, self._env.n_uavs), dtype=np.int64)   # absent (terminated) agents hover
        for agent, action in actions.items():
            if agent not in self.agents:
                raise ValueError(f"unknown or finished agent {agent!r}")
            joint[0, self.possible_agents.index(agent)] = int(action)
        out = self._env.step(joint)
        self._last = out
        live = list(self.agents)
        obs = self._observations(live)
        reward = float(out.reward[0])
        rewards = dict.fromkeys(live, reward)
        dead = ~out.info.alive[0]
        terminations = {a: bool(dead[self.possible_agents.index(a)]) for a in live}
        truncations = dict.fromkeys(live, bool(out.truncated[0]))
        support = float(out.info.support_rate[0])
        infos: dict[str, dict[str, Any]] = {a: {"support_rate": support} for a in live}
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        if self._last is None:
            raise RuntimeError("call reset() first")
        return normalize_state(self._last.state[0], self.config)

    def render(self) -> None:
        return None

    def close(self) -> None:
        return None

    def _observations(self, agents: list[str] | None = None) -> dict[str, np.ndarray]:
        norm = np.clip(normalize_observations(self._last.observations[0], self.config), self._obs_low,
                       self._obs_high)
        names = agents if agents is not None else self.agents
        return {a: norm[self.possible_agents.index(a)] for a in names}
