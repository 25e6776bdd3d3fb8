"""The limits the recorder checks each message against before it writes it (docs/fleet.md "Bounded cost
per message"): every topic of the table (:mod:`qmacn_ros.interface.topics`) that has limits
(:func:`qmacn_ros.interface.message_limits.topic_limit`), for the fleet of the profile.

The recorder flies no actor, so its parameter-packet limit admits the widest actor the profile builds
for any algorithm (:data:`qmacn_ros.learning.algorithms.ALGORITHMS`: one of each actor kind), whichever
the learner trains. Topics without limits (``/diagnostics``, the standard views, ``/tf``...) and topics
outside the table are recorded as they arrive.
"""

from __future__ import annotations

from typing import Any

from qmacn_ros.env.mobile_access import N_ACTIONS
from qmacn_ros.fleet.packing import layout_of
from qmacn_ros.interface import topics
from qmacn_ros.interface.message_limits import ParameterCounts, Sizes, TopicLimit, topic_limit
from qmacn_ros.learning.algorithms import ALGORITHMS, NetworkSizes, build_actor


def recorder_sizes(project: Any) -> Sizes:
    """The sizes of genuine messages of ``project``'s fleet (a ``ProjectConfig``), with every actor kind's
    parameter counts."""
    env = project.env
    sizes = NetworkSizes(env.world.n_uavs, env.obs_dim, env.state_dim, N_ACTIONS)
    first_of_kind = {recipe.actor: algo for algo, recipe in reversed(ALGORITHMS.items())}
    actors = [build_actor(algo, project.actor, project.critic, project.training, sizes, 0, 0)
              for algo in first_of_kind.values()]
    return Sizes(sizes.n_uavs, sizes.obs_dim, sizes.state_dim, N_ACTIONS,
                 ParameterCounts.widest(layout_of(a) for a in actors), n_users=env.world.n_users)


def recorded_limits(sizes: Sizes, namespace: str = topics.NAMESPACE) -> dict[str, TopicLimit]:
    """The limit of every full topic name of the table that has limits, for a fleet of ``sizes``."""
    limits = {}
    for name, (row, _) in topics.fleet_topics(sizes.n_uavs, namespace).items():
        try:
            limits[name] = topic_limit(row, sizes)
        except ValueError:  # no limits: recorded as it arrives
            continue
    return limits
