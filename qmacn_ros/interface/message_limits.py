"""The size and shape limits of every topic a fleet node takes from the domain (docs/fleet.md "Bounded
cost per message"), derived from the profile's sizes: the CDR layout of each message type
(:mod:`qmacn_ros.interface.cdr`, the fields of msg_defs/msg and std_msgs) and the longest each string and
sequence may be. A genuine message is never near them; anything longer is rejected from its raw bytes
before rclpy converts it or a signature is checked.
"""

from __future__ import annotations

from dataclasses import dataclass

from qmacn_ros.interface import topics
from qmacn_ros.interface.cdr import (
    HEADER,
    Layout,
    Limits,
    max_bytes,
    prim,
    seq,
    string,
    strings,
    struct_of,
    structs,
)
from qmacn_ros.interface.parameters import Layout as ParameterLayout
from qmacn_ros.interface.topics import Topic

# A signature field holds the 16-byte stamp and at most an Ed25519 signature (64 bytes): fleet/auth.py
MAX_SIGNATURE_BYTES = 16 + 64
# A signed status ends with the run id and 8 signature words (fleet/signing.py TRAILER_WORDS)
MAX_STATUS_TRAILER_WORDS = 1 + 8
MAX_STRING = 256  # frame ids, profile digests (16 characters), tensor names
MAX_ARCHITECTURE = 1024  # an actor's architecture string (about 70 characters for the QMACN actor)

MOVE: Layout = (HEADER, prim("episode", "u32"), prim("step", "u32"), prim("uav_id", "u8"),
                prim("action", "u8"), prim("policy_version", "u64"), seq("action_probabilities", "f32"),
                prim("explored", "bool"), seq("signature", "u8"))
OBSERVATION: Layout = (HEADER, prim("episode", "u32"), prim("step", "u32"), prim("uav_id", "u8"),
                       seq("values", "f32"), prim("alive", "bool"), prim("explore", "bool"),
                       prim("epsilon", "f32"), string("env_digest"), seq("signature", "u8"))
EXPERIENCE: Layout = (HEADER, prim("episode", "u32"), prim("step", "u32"), prim("num_uavs", "u32"),
                      prim("obs_dim", "u32"), seq("state", "f32"), seq("observations", "f32"),
                      seq("actions", "u8"), prim("reward", "f32"), seq("next_state", "f32"),
                      seq("next_observations", "f32"), prim("truncated", "bool"), prim("terminated", "bool"),
                      string("env_digest"), seq("signature", "u8"))
ACTOR_PARAMETERS: Layout = (HEADER, prim("version", "u64"), prim("uav_id", "u8"), string("architecture"),
                            seq("values", "f32"), strings("names"), seq("ranks", "u8"),
                            seq("shape_dims", "u32"), prim("checksum", "u32"), string("env_digest"),
                            seq("signature", "u8"))
STATUS: Layout = (struct_of("layout", structs("dim", string("label"), prim("size", "u32"),
                                              prim("stride", "u32")), prim("data_offset", "u32")),
                  seq("data", "u64"))  # std_msgs/UInt64MultiArray


@dataclass(frozen=True)
class Sizes:
    """What a receiver knows of genuine messages from its profile (and, for parameters, its actor)."""

    n_uavs: int
    obs_dim: int
    state_dim: int
    n_actions: int
    actor: ParameterLayout | None = None  # the receiving agent's actor (parameter packets)


@dataclass(frozen=True)
class TopicLimit:
    """One topic's check: its layout, the limits and the byte limit they imply."""

    layout: Layout
    limits: Limits
    max_bytes: int


def _limit(layout: Layout, **counts: int) -> TopicLimit:
    limits = Limits({"header.frame_id": MAX_STRING, "env_digest": MAX_STRING,
                     "signature": MAX_SIGNATURE_BYTES, **counts}, string=MAX_STRING)
    return TopicLimit(layout, limits, max_bytes(layout, limits))


STATUS_WORDS = {topics.LEARNER_STATUS: 3, topics.AGENT_STATUS: 2, topics.RECORDER_STATUS: 5}  # status.py


def topic_limit(row: Topic, sizes: Sizes) -> TopicLimit:
    """The check of the table's ``row`` for a receiver of ``sizes``; ValueError for a topic no fleet node
    takes from the domain."""
    m, obs = sizes.n_uavs, sizes.obs_dim
    if row == topics.MOVE:
        return _limit(MOVE, action_probabilities=sizes.n_actions)
    if row == topics.OBSERVATION:
        return _limit(OBSERVATION, values=obs)
    if row == topics.EXPERIENCE:
        return _limit(EXPERIENCE, state=sizes.state_dim, next_state=sizes.state_dim, observations=m * obs,
                      next_observations=m * obs, actions=m)
    if row == topics.ACTOR_PARAMETERS:
        if sizes.actor is None:
            raise ValueError("the limits of parameter packets need the receiving actor's layout")
        actor = sizes.actor
        return _limit(ACTOR_PARAMETERS, architecture=MAX_ARCHITECTURE, values=actor.size,
                      names=len(actor.names), ranks=len(actor.names), shape_dims=len(actor.shape_dims))
    if row in STATUS_WORDS:
        return _limit(STATUS, data=STATUS_WORDS[row] + MAX_STATUS_TRAILER_WORDS)
    raise ValueError(f"no limits for {row.relative}: no fleet node takes it from the domain")
