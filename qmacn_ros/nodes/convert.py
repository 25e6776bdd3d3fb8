"""Conversions between ``qmacn_msgs`` messages and numpy, with validation of incoming messages.

Builders (``*_msg``) turn core values into messages; parsers (``parse_*``) turn received messages into
numpy values and raise :class:`qmacn_ros.interface.malformed.MalformedError` (with a short ``reason``, the key
of the receiving node's drop counter; parameter packets raise the same) for anything a node must not act
on: wrong sizes, NaN or infinity, an index out of range.
"""

from __future__ import annotations

import array
import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from qmacn_msgs.msg import (
    ActorParameters,
    EpisodeMetrics,
    Experience,
    Move,
    Observation,
    UavState,
    UserStates,
)
from std_msgs.msg import Header

from qmacn_ros.env.episode_metrics import MSG_PER_UAV, EpisodeRecord
from qmacn_ros.fleet.sim_effects import Views
from qmacn_ros.interface import parameters
from qmacn_ros.interface.malformed import MalformedError, check_env_digest
from qmacn_ros.interface.parameters import ParameterPacket, layout_from_fields

FRAME_ID = "map"
SINR_NOT_SERVED_DB = -1000.0  # UserStates.sinr_db of a user nobody serves (-inf is not portable)

# Reasons a message is dropped (keys of the drop counters).
WRONG_UAV = "wrong_uav"
WRONG_SIZE = "wrong_size"
NOT_FINITE = "not_finite"
OUT_OF_RANGE = "out_of_range"


def f32(values: np.ndarray) -> array.array:
    """A float32[] field value."""
    return array.array("f", np.ascontiguousarray(values, dtype=np.float32).tobytes())


def f64(values: np.ndarray) -> array.array:
    """A float64[] field value."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def header(stamp: Time) -> Header:
    return Header(stamp=stamp, frame_id=FRAME_ID)


# --- sim -> agents, viewers, learner -----------------------------------------------------------


def observation_msg(
    stamp: Time, episode: int, step: int, uav_id: int, values: np.ndarray, alive: bool, explore: bool,
    epsilon: float, reuse: Observation | None = None, env_digest: str = "",
) -> Observation:
    """An Observation; with ``reuse``, every field of that message is overwritten (see :func:`move_msg`)."""
    msg = Observation() if reuse is None else reuse
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_ID
    msg.episode = episode
    msg.step = step
    msg.uav_id = uav_id
    msg.values = f32(values)
    msg.alive = bool(alive)
    msg.explore = bool(explore)
    msg.epsilon = float(epsilon)
    msg.env_digest = env_digest
    return msg


def uav_state_msgs(
    stamp: Time, episode: int, step: int, uav_xy: np.ndarray, gps_xy: np.ndarray, altitude_m: np.ndarray,
    energy_j: np.ndarray, capacity_j: float, alive: np.ndarray,
) -> list[UavState]:
    """One UavState per UAV (arrays of the environment's batch row 0)."""
    msgs = []
    for m in range(len(uav_xy)):
        z = float(altitude_m[m])
        msgs.append(UavState(
            header=header(stamp), episode=episode, step=step, uav_id=m,
            true_position=Point(x=float(uav_xy[m, 0]), y=float(uav_xy[m, 1]), z=z),
            gps_position=Point(x=float(gps_xy[m, 0]), y=float(gps_xy[m, 1]), z=z),
            altitude_m=z, residual_energy_j=float(energy_j[m]),
            battery_fraction=float(min(max(energy_j[m] / capacity_j, 0.0), 1.0)),
            alive=bool(alive[m]),
        ))
    return msgs


def users_msg(
    stamp: Time, episode: int, step: int, reward: float, overlap: float, user_xy: np.ndarray,
    traffic_class: np.ndarray, requested_rate_mbps: np.ndarray, serving_uav: np.ndarray,
    rate_mbps: np.ndarray, shannon_mbps: np.ndarray, sinr_db: np.ndarray, qos: np.ndarray,
) -> UserStates:
    """The users after ``step`` moves, with the step's reward r (0 at reset) and overlap rate tau."""
    served = np.asarray(serving_uav) >= 0
    sinr = np.where(served & np.isfinite(sinr_db), sinr_db, SINR_NOT_SERVED_DB)
    return UserStates(
        header=header(stamp), episode=episode, step=step, reward=float(reward), overlap=float(overlap),
        positions=[Point(x=float(x), y=float(y), z=0.0) for x, y in np.asarray(user_xy)],
        traffic_class=array.array("B", np.asarray(traffic_class, dtype=np.uint8).tobytes()),
        requested_rate_mbps=f64(requested_rate_mbps),
        serving_uav=array.array("h", np.asarray(serving_uav, dtype=np.int16).tobytes()),
        achieved_rate_mbps=f64(rate_mbps), shannon_rate_mbps=f64(shannon_mbps), sinr_db=f64(sinr),
        qos=f64(qos),
    )


def uav_states_of(stamp: Time, views: Views, capacity_j: float) -> list[UavState]:
    """The UavState messages of one :class:`~qmacn_ros.fleet.sim_effects.Views` effect."""
    i = views.out.info
    return uav_state_msgs(stamp, views.episode, views.step, i.uav_xy[0], i.gps_xy[0], i.altitude_m[0],
                          i.energy_j[0], capacity_j, i.alive[0])


def users_of(stamp: Time, views: Views) -> UserStates:
    """The UserStates message of one :class:`~qmacn_ros.fleet.sim_effects.Views` effect."""
    i = views.out.info
    return users_msg(stamp, views.episode, views.step, views.out.reward[0], i.overlap[0], i.user_xy[0],
                     i.traffic_class[0], i.requested_rate_mbps[0], i.serving_uav[0], i.rate_mbps[0],
                     i.shannon_mbps[0], i.sinr_db[0], i.qos[0])


def experience_msg(
    stamp: Time, episode: int, step: int, state: np.ndarray, observations: np.ndarray, actions: np.ndarray,
    reward: float, next_state: np.ndarray, next_observations: np.ndarray, terminated: bool, truncated: bool,
    env_digest: str = "",
) -> Experience:
    n_uavs, obs_dim = np.shape(observations)
    return Experience(
        header=header(stamp), episode=episode, step=step, num_uavs=n_uavs, obs_dim=obs_dim,
        state=f32(state), observations=f32(observations),
        actions=array.array("B", np.asarray(actions, dtype=np.uint8).tobytes()), reward=float(reward),
        next_state=f32(next_state), next_observations=f32(next_observations),
        terminated=bool(terminated), truncated=bool(truncated), env_digest=env_digest,
    )


def metrics_msg(stamp: Time, record: EpisodeRecord) -> EpisodeMetrics:
    fields = record.msg_fields()
    fields.update({name: f64(fields[name]) for name in MSG_PER_UAV})
    return EpisodeMetrics(header=header(stamp), **fields)


# --- agent -> sim -------------------------------------------------------------------------------


def move_msg(
    stamp: Time, episode: int, step: int, uav_id: int, action: int, policy_version: int,
    probabilities: np.ndarray, explored: bool, reuse: Move | None = None,
) -> Move:
    """A Move; with ``reuse``, every field of that message is overwritten instead (no allocation per
    step: rclpy serializes a message when it is published, so a publisher may reuse one)."""
    msg = Move() if reuse is None else reuse
    msg.header.stamp = stamp
    msg.header.frame_id = FRAME_ID
    msg.episode = episode
    msg.step = step
    msg.uav_id = uav_id
    msg.action = int(action)
    msg.policy_version = int(policy_version)
    msg.action_probabilities = f32(probabilities)
    msg.explored = bool(explored)
    return msg


@dataclass(frozen=True)
class ParsedMove:
    uav_id: int
    episode: int
    step: int
    action: int
    policy_version: int


def parse_move(msg: Move, n_actions: int) -> ParsedMove:
    """Check the parts of a Move the lockstep does not (uav_id, action, step are its business)."""
    probs = np.frombuffer(msg.action_probabilities, dtype=np.float32)
    if probs.size not in (0, n_actions):
        raise MalformedError(WRONG_SIZE, f"action_probabilities has {probs.size} values, "
                                         f"expected 0 or {n_actions}")
    if not np.all(np.isfinite(probs)):
        raise MalformedError(NOT_FINITE, "action_probabilities contains NaN or infinity")
    return ParsedMove(int(msg.uav_id), int(msg.episode), int(msg.step), int(msg.action),
                      int(msg.policy_version))


# --- sim -> agent ------------------------------------------------------------------------------


def parse_observation(msg: Observation, uav_id: int, obs_dim: int, env_digest: str | None = None
                      ) -> np.ndarray:
    """The raw observation o_m (float64, shape (obs_dim,)) of a message addressed to ``uav_id``; with
    ``env_digest``, one made under another env section is dropped (PROFILE_MISMATCH)."""
    if env_digest is not None:
        check_env_digest(msg.env_digest, env_digest, f"observation ({msg.episode}, {msg.step})")
    if msg.uav_id != uav_id:
        raise MalformedError(WRONG_UAV, f"observation for UAV {msg.uav_id} on the topic of UAV {uav_id}")
    values = np.frombuffer(msg.values, dtype=np.float32)
    if values.size != obs_dim:
        raise MalformedError(WRONG_SIZE, f"observation has {values.size} values, expected {obs_dim}")
    if not np.all(np.isfinite(values)):
        raise MalformedError(NOT_FINITE, "observation contains NaN or infinity")
    if msg.explore and not (math.isfinite(msg.epsilon) and 0.0 <= msg.epsilon <= 1.0):
        raise MalformedError(OUT_OF_RANGE, f"epsilon must be in [0, 1], got {msg.epsilon}")
    return values.astype(np.float64)


# --- learner -> agents -------------------------------------------------------------------------


def parameters_msg(stamp: Time, packet: ParameterPacket) -> ActorParameters:
    return ActorParameters(
        header=header(stamp), version=packet.version, uav_id=packet.uav_id, architecture=packet.architecture,
        values=f32(packet.values), names=list(packet.layout.names),
        ranks=array.array("B", bytes(packet.layout.ranks)),
        shape_dims=array.array("I", packet.layout.shape_dims), checksum=packet.checksum,
        env_digest=packet.env_digest,
    )


def parse_parameters(msg: ActorParameters, env_digest: str | None = None) -> ParameterPacket:
    """The packet of an ActorParameters message; inconsistent shape fields raise MalformedError, and so
    does (with ``env_digest``) a packet of a learner that runs another env section (WRONG_PROFILE)."""
    if env_digest is not None:
        check_env_digest(msg.env_digest, env_digest, f"parameters v{msg.version}",
                         parameters.WRONG_PROFILE)
    layout = layout_from_fields(msg.names, msg.ranks, msg.shape_dims)
    return ParameterPacket(
        version=int(msg.version), uav_id=int(msg.uav_id), architecture=str(msg.architecture),
        values=np.frombuffer(msg.values, dtype=np.float32).copy(), layout=layout, checksum=int(msg.checksum),
        env_digest=str(msg.env_digest),
    )


# --- sim -> learner ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Transition:
    """One joint transition xi in raw physical units (as the sim's environment produced it)."""

    episode: int
    step: int
    state: np.ndarray  # (state_dim,)
    observations: np.ndarray  # (M, obs_dim)
    actions: np.ndarray  # (M,) int64
    reward: float
    next_state: np.ndarray
    next_observations: np.ndarray
    terminated: bool  # no UAV alive after it (no bootstrap from s')
    truncated: bool   # the time limit cut the episode here (an old bag's ``done``: any end)


def parse_experience(msg: Experience, n_uavs: int, obs_dim: int, state_dim: int,
                     n_actions: int, env_digest: str | None = None) -> Transition:
    """The raw transition of an Experience message (sizes, finiteness and action range checked; with
    ``env_digest``, one made under another env section is dropped, PROFILE_MISMATCH)."""
    if env_digest is not None:
        check_env_digest(msg.env_digest, env_digest, f"experience ({msg.episode}, {msg.step})")
    if msg.num_uavs != n_uavs or msg.obs_dim != obs_dim:
        raise MalformedError(WRONG_SIZE, f"experience is for {msg.num_uavs} UAVs x {msg.obs_dim} observation "
                                    f"values, the learner has {n_uavs} x {obs_dim}")
    arrays = {}
    for name, size in (("state", state_dim), ("observations", n_uavs * obs_dim), ("next_state", state_dim),
                       ("next_observations", n_uavs * obs_dim)):
        values = np.frombuffer(getattr(msg, name), dtype=np.float32)
        if values.size != size:
            raise MalformedError(WRONG_SIZE, f"{name} has {values.size} values, expected {size}")
        if not np.all(np.isfinite(values)):
            raise MalformedError(NOT_FINITE, f"{name} contains NaN or infinity")
        arrays[name] = values.astype(np.float64)
    actions = np.frombuffer(bytes(msg.actions), dtype=np.uint8).astype(np.int64)
    if actions.size != n_uavs:
        raise MalformedError(WRONG_SIZE, f"actions has {actions.size} values, expected {n_uavs}")
    if np.any(actions >= n_actions):
        raise MalformedError(OUT_OF_RANGE, f"action index out of range [0, {n_actions}): {actions.tolist()}")
    if not math.isfinite(msg.reward):
        raise MalformedError(NOT_FINITE, "reward is NaN or infinite")
    return Transition(
        episode=int(msg.episode), step=int(msg.step), state=arrays["state"],
        observations=arrays["observations"].reshape(n_uavs, obs_dim), actions=actions,
        reward=float(msg.reward), next_state=arrays["next_state"],
        next_observations=arrays["next_observations"].reshape(n_uavs, obs_dim),
        terminated=bool(msg.terminated), truncated=bool(msg.truncated),
    )

