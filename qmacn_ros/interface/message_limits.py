"""The size and shape limits of every topic a fleet node takes from the domain and of every topic the
recorder records from the table (docs/fleet.md "Bounded cost per message"), derived from the profile's
sizes: the CDR layout of each message type (:mod:`qmacn_ros.interface.cdr`, the fields of msg_defs/msg,
std_msgs and visualization_msgs) and the longest each string and sequence may be. A genuine message is
never near them; anything longer is rejected from its raw bytes before rclpy converts it, a signature is
checked or the recorder writes it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from qmacn_ros.interface import topics
from qmacn_ros.interface.cdr import (
    HEADER,
    Layout,
    Limits,
    appended,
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
# what the lockstep decides a move by, the primitives after its Header (fleet/lockstep.py Lockstep.check)
MOVE_KEY = tuple(f.kind for f in MOVE[1:6])  # episode, step, uav_id, action, policy_version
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
_POINT = (prim("x", "f64"), prim("y", "f64"), prim("z", "f64"))
UAV_STATE: Layout = (HEADER, prim("episode", "u32"), prim("step", "u32"), prim("uav_id", "u8"),
                     struct_of("true_position", *_POINT), struct_of("gps_position", *_POINT),
                     prim("altitude_m", "f64"), prim("residual_energy_j", "f64"),
                     prim("battery_fraction", "f64"),
                     prim("alive", "bool"))
USER_STATES: Layout = (HEADER, prim("episode", "u32"), prim("step", "u32"), prim("reward", "f64"),
                       prim("overlap", "f64"), structs("positions", *_POINT), seq("traffic_class", "u8"),
                       seq("requested_rate_mbps", "f64"), seq("serving_uav", "i16"),
                       seq("achieved_rate_mbps", "f64"), seq("shannon_rate_mbps", "f64"),
                       seq("sinr_db", "f64"), seq("qos", "f64"))
USER_FIELDS = ("positions", "traffic_class", "requested_rate_mbps", "serving_uav", "achieved_rate_mbps",
               "shannon_rate_mbps", "sinr_db", "qos")  # one element per user
EPISODE_METRICS: Layout = (HEADER, prim("episode", "u32"), string("mode"), prim("steps", "u32"),
                           prim("total_reward", "f64"), prim("mean_support_rate", "f64"),
                           prim("mean_total_qos", "f64"), prim("mean_overlap", "f64"),
                           seq("energy_consumed_j", "f64"), seq("final_residual_j", "f64"),
                           prim("mean_residual_j", "f64"), prim("move_timeouts", "u32"),
                           prim("epsilon", "f32"), prim("policy_version", "u64"),
                           appended(seq("signature", "u8")))  # bags recorded before #26 hold none
_RGBA = (prim("r", "f32"), prim("g", "f32"), prim("b", "f32"), prim("a", "f32"))
MARKER: Layout = (HEADER, string("ns"), prim("id", "i32"), prim("type", "i32"), prim("action", "i32"),
                  struct_of("pose", struct_of("position", *_POINT),
                            struct_of("orientation", *_POINT, prim("w", "f64"))),
                  struct_of("scale", *_POINT), struct_of("color", *_RGBA),
                  struct_of("lifetime", prim("sec", "i32"), prim("nanosec", "u32")),
                  prim("frame_locked", "bool"),
                  structs("points", *_POINT), structs("colors", *_RGBA), string("texture_resource"),
                  struct_of("texture", HEADER, string("format"), seq("data", "u8")),
                  structs("uv_coordinates", prim("u", "f32"), prim("v", "f32")), string("text"),
                  string("mesh_resource"), struct_of("mesh_file", string("filename"), seq("data", "u8")),
                  prim("mesh_use_embedded_materials", "bool"))  # visualization_msgs/Marker (Jazzy)
MARKER_ARRAY: Layout = (structs("markers", *MARKER),)  # nodes/markers.py: 2 per UAV and one of the users
STATUS: Layout = (struct_of("layout", structs("dim", string("label"), prim("size", "u32"),
                                              prim("stride", "u32")), prim("data_offset", "u32")),
                  seq("data", "u64"))  # std_msgs/UInt64MultiArray


@dataclass(frozen=True)
class ParameterCounts:
    """The most values, tensors and shape dimensions a parameter packet may hold."""

    values: int
    names: int
    shape_dims: int

    @classmethod
    def widest(cls, layouts: Iterable[ParameterLayout]) -> ParameterCounts:
        """Each count the largest of ``layouts``' (the recorder: every actor the profile builds)."""
        layouts = list(layouts)
        return cls(max(a.size for a in layouts), max(len(a.names) for a in layouts),
                   max(len(a.shape_dims) for a in layouts))


@dataclass(frozen=True)
class Sizes:
    """What a receiver knows of genuine messages from its profile (and, for parameters, its actor)."""

    n_uavs: int
    obs_dim: int
    state_dim: int
    n_actions: int
    actor: ParameterLayout | ParameterCounts | None = None  # the receiving agent's actor (parameter packets)
    n_users: int = 0  # ground users (user states, markers); 0: unknown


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
    """The check of the table's ``row`` for a receiver of ``sizes``; ValueError for a topic without limits
    (the graph-wide standard topics and the standard views: nothing in the fleet reads them from the
    domain, the recorder records them unchecked) or when ``sizes`` lacks what the limits need."""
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
        if not isinstance(actor, ParameterCounts):
            actor = ParameterCounts.widest([actor])
        return _limit(ACTOR_PARAMETERS, architecture=MAX_ARCHITECTURE, values=actor.values,
                      names=actor.names, ranks=actor.names, shape_dims=actor.shape_dims)
    if row in STATUS_WORDS:
        return _limit(STATUS, data=STATUS_WORDS[row] + MAX_STATUS_TRAILER_WORDS)
    if row == topics.UAV_STATES:
        return _limit(UAV_STATE)
    if row == topics.EPISODE_METRICS:
        return _limit(EPISODE_METRICS, energy_consumed_j=m, final_residual_j=m)
    if row in (topics.USERS, topics.MARKERS) and sizes.n_users < 1:
        raise ValueError(f"the limits of {row.relative} need the number of users")
    if row == topics.USERS:
        return _limit(USER_STATES, **dict.fromkeys(USER_FIELDS, sizes.n_users))
    if row == topics.MARKERS:
        return _limit(MARKER_ARRAY, **{"markers": 2 * m + 1, "markers.points": sizes.n_users,
                                       "markers.colors": sizes.n_users})
    raise ValueError(f"no limits for {row.relative}: nothing in the fleet reads it from the domain")
