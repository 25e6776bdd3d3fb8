"""One agent's policy: the actor it flies, the parameter packets it takes, and its action choice.

:class:`AgentPolicy` holds UAV m's actor. It starts with the actor of the fleet's algorithm
(``qmacn_ros.learning.algorithms.build_actor``, the learner's and the offline trainer's builder, so
version 0 is the learner's initial actor) and takes a parameter packet for any actor the profile builds
for an algorithm of ``ALGORITHMS``: a packet naming another architecture than the one it flies brings in
a network of that architecture. A packet it cannot use (an architecture no algorithm builds from this
profile, a wrong layout, CRC, length, non-finite values, an old version) is dropped, counted by reason
in the node's :class:`~qmacn_ros.fleet.drops.DropCounter` and logged at most once per second.

:func:`choose` is the agent's action for one observation: pi(. | o_m) of the actor, then
``qmacn_ros.learning.actions.epsilon_greedy`` (the batched function of the offline rollout) with
B = M = 1, so both draw their random numbers in the same order and give the same action from the same
RNG state (tested). The Move reports the action, the policy pi(a | o_m) and whether it was explored.
No rclpy here (tested in ``test/test_fleet_agent_policy.py``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from qmacn_ros.fleet import packing
from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.guard import RateLimitedLog
from qmacn_ros.interface import parameters
from qmacn_ros.interface.malformed import MalformedError
from qmacn_ros.learning.actions import epsilon_greedy
from qmacn_ros.learning.algorithms import ALGORITHMS, NetworkSizes, build_actor
from qmacn_ros.quantum import QuantumActor
from qmacn_ros.schema import ConfigError, replace
from qmacn_ros.seeding import agent_shot_seed


@dataclass(frozen=True)
class Choice:
    action: int
    probabilities: np.ndarray  # (n_actions,) float64, softmax of the actor's logits
    explored: bool


def probabilities(actor: torch.nn.Module, x: np.ndarray) -> np.ndarray:
    """pi_theta_m(. | o_m) (n_actions,) float64 for one normalised observation ``x`` (obs_dim,)."""
    if isinstance(actor, QuantumActor):
        return actor.action_probabilities(x)  # numpy fast path where it applies (docs/fleet.md "Speed")
    with torch.inference_mode():  # learning.actions.action_probabilities for B = M = 1 (tested), cheaper
        logits = actor(torch.as_tensor(np.asarray(x, dtype=np.float32)).reshape(1, -1))
        return torch.softmax(logits, dim=-1).double().numpy()[0]  # pi_theta_m = softmax(Q), section 5-B


def choose(actor: torch.nn.Module, x: np.ndarray, epsilon: float, rng: np.random.Generator,
           selection: str = "argmax") -> Choice:
    """Epsilon-greedy action of ``actor`` for one normalised observation ``x`` (obs_dim,)."""
    probs = probabilities(actor, x)
    actions, explored = epsilon_greedy(probs.reshape(1, 1, -1), (1, 1), epsilon, rng, selection, probs.size)
    return Choice(action=int(actions[0, 0]), probabilities=probs, explored=bool(explored[0, 0]))


class AgentPolicy:
    """UAV ``uav_id``'s actor on its agent; see the module docstring.

    ``project`` is the fleet's profile (``qmacn_ros.interface.profile.ProjectConfig``: its ``env``,
    ``actor``, ``critic`` and ``training`` sections size and configure the networks), ``algo`` the
    fleet's algorithm (a key of ``ALGORITHMS``), ``seed`` the run's. ``shots`` > 0 makes a quantum actor
    estimate its expectations from that many sampled bitstrings per decision, as a QPU would, on the
    agent's own seeded RNG (``seeding.agent_shot_seed``); 0 keeps the profile's ``actor.shots``.
    ``drops`` and ``log`` are the node's drop counter and warning logger.
    """

    def __init__(self, project: Any, algo: str, seed: int, uav_id: int, drops: DropCounter | None = None,
                 log: Callable[[str], None] | None = None, interval_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic, shots: int = 0) -> None:
        if shots > 0:
            if algo not in ALGORITHMS:
                raise ConfigError("agent.algo", f"unknown algorithm {algo!r} "
                                                f"(known: {', '.join(ALGORITHMS)})")
            if ALGORITHMS[algo].actor != "quantum":
                raise ConfigError("agent.shots", f"applies to quantum actors; {algo} flies "
                                                 f"{ALGORITHMS[algo].actor} actors")
            project = dataclasses.replace(project, actor=replace(project.actor, "actor", shots=int(shots)))
        self.project, self.seed, self.uav_id = project, int(seed), int(uav_id)
        self._shot_rng = torch.Generator().manual_seed(agent_shot_seed(self.seed, self.uav_id))
        env = project.env
        self.sizes = NetworkSizes(env.world.n_uavs, env.obs_dim, env.state_dim)
        self.drops = drops if drops is not None else DropCounter()
        self._log = RateLimitedLog(log, interval_s, clock)
        self.actor = self._build(algo)  # version 0: the learner's initial actor of the same seed
        self.actor.eval()
        self.version = 0
        self.staged: tuple[int, np.ndarray, torch.nn.Module] | None = None
        self._networks = {self.architecture: self.actor}  # every architecture built so far
        self._buildable: dict[str, tuple[str, ...]] | None = None  # architecture -> algorithms (lazy)

    @property
    def shots_text(self) -> str:
        """How the actor's expectations are taken: 'exact expectations' or 'S shots per decision'."""
        shots = getattr(getattr(self.actor, "config", None), "shots", 0)
        return f"{shots} shots per decision" if shots else "exact expectations"

    @property
    def architecture(self) -> str:
        return self.actor.architecture()

    @property
    def layout(self) -> parameters.Layout:
        return packing.layout_of(self.actor)

    @property
    def newest_version(self) -> int:
        """The newest valid parameter version received (staged or in use)."""
        return self.staged[0] if self.staged is not None else self.version

    def _build(self, algo: str) -> torch.nn.Module:
        p = self.project
        actor = build_actor(algo, p.actor, p.critic, p.training, self.sizes, self.seed, self.uav_id)
        if isinstance(actor, QuantumActor):
            actor.shot_generator = self._shot_rng   # used only when the actor samples shots
        return actor

    def buildable(self) -> dict[str, tuple[str, ...]]:
        """Every actor architecture this profile builds, with the algorithms that fly it."""
        if self._buildable is None:
            kinds: dict[str, list[str]] = {}
            for algo, recipe in ALGORITHMS.items():
                kinds.setdefault(recipe.actor, []).append(algo)
            self._buildable = {}
            for algos in kinds.values():
                network = self._build(algos[0])
                self._networks.setdefault(network.architecture(), network)  # keeps the one flown
                self._buildable[network.architecture()] = tuple(algos)
        return self._buildable

    def _network_for(self, architecture: str) -> torch.nn.Module:
        """The network of ``architecture`` (the one flown, or one built for it); MalformedError if none."""
        network = self._networks.get(architecture)
        if network is None and architecture in self.buildable():
            network = self._networks[architecture]
        if network is None:
            known = "; ".join(f"{a!r} ({', '.join(algos)})" for a, algos in self.buildable().items())
            raise MalformedError(parameters.WRONG_ARCHITECTURE,
                                 f"names the architecture {architecture!r}, which this agent cannot build "
                                 f"from its profile (it builds {known})")
        return network

    def offer(self, packet: parameters.ParameterPacket) -> bool:
        """Stage ``packet`` for :meth:`swap`; False when it is dropped (counted by reason and logged)."""
        try:
            network = self._network_for(packet.architecture)
            values = parameters.validate(packet, self.uav_id, network.architecture(),
                                         packing.layout_of(network))
            if packet.version <= self.newest_version:
                raise MalformedError(parameters.OLD_VERSION, f"have v{self.newest_version}")
        except MalformedError as exc:
            n = self.drops.add(exc.reason)
            self._log(f"dropped parameters v{packet.version} for UAV {packet.uav_id}: {exc} ({n} so far)")
            return False
        self.staged = (packet.version, values, network)
        return True

    def swap(self) -> str | None:
        """Fly the staged parameters (between steps, before the next answer); the line to log, if any."""
        if self.staged is None:
            return None
        version, values, network = self.staged
        packing.apply(network, values)
        network.eval()
        line = f"using actor parameters v{version} (was v{self.version})"
        if network is not self.actor:
            line += f", architecture {network.architecture()} (was {self.architecture})"
        self.actor, self.version, self.staged = network, version, None
        return line
