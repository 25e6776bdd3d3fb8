"""What the sim sees of its peers on the ROS graph: the node counts (:class:`PeerCounts`), the loop judges
(:meth:`qmacn_ros.fleet.sim_loop.SimLoop.peers`) into :class:`Peers`."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Peers:
    """What the node sees of the ROS graph (computed only while the loop waits for it)."""

    ready: bool  # every agent, the learner and the recorder (as configured) matched the sim's topics
    agents: tuple[bool, ...] = ()  # agent m publishes a policy status (waited for at a sync point)
    learner: bool = True  # a learner status publisher exists (else a sync point does not wait for it)


@dataclass(frozen=True)
class PeerCounts:
    """What the ROS graph shows of the sim's topics: the node counts, :meth:`SimLoop.peers` judges."""

    observation_subs: tuple[int, ...]  # subscribers of each UAV's observation topic
    experience_subs: int
    view_subs: tuple[int, ...]  # of uav_states, users, episode_metrics (and markers when published)
    parameter_pubs: int  # publishers of the actor parameters
    move_pubs: tuple[int, ...]  # of each UAV's move topic
    agent_status_pubs: tuple[int, ...]
    learner_status_pubs: int
