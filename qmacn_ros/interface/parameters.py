"""Actor parameter packets (the content of ``qmacn_msgs/ActorParameters``): layout, checksum, validation.

A packet carries one actor's flat float32 parameter vector, the tensor names and shapes it is made
of, the network's architecture string and a CRC-32 (zlib) of the values as little-endian float32
bytes. An agent applies a packet only when all of these match its own network; otherwise the packet
is dropped (:class:`qmacn_ros.interface.malformed.MalformedError` with one of the reasons below) and the
agent keeps its current parameters. Packing a network and applying a packet to one (torch) is
:mod:`qmacn_ros.fleet.packing`.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from qmacn_ros.interface.malformed import MalformedError

# Reasons a packet is rejected (also the keys of the agent's drop counter).
WRONG_UAV = "param_wrong_uav"
WRONG_ARCHITECTURE = "param_architecture"
WRONG_SHAPE = "param_shape"
WRONG_LENGTH = "param_length"
WRONG_CHECKSUM = "param_checksum"
NOT_FINITE = "param_not_finite"
OLD_VERSION = "param_old_version"
WRONG_PROFILE = "param_profile"  # packed by a learner on another env section (malformed.check_env_digest)


@dataclass(frozen=True)
class Layout:
    """Names and shapes of a network's parameter tensors, in its flat-vector order."""

    names: tuple[str, ...]
    shapes: tuple[tuple[int, ...], ...]

    @property
    def size(self) -> int:
        return int(sum(int(np.prod(s, dtype=np.int64)) for s in self.shapes))

    @property
    def ranks(self) -> tuple[int, ...]:
        return tuple(len(s) for s in self.shapes)

    @property
    def shape_dims(self) -> tuple[int, ...]:
        return tuple(d for s in self.shapes for d in s)


@dataclass(frozen=True)
class ParameterPacket:
    """One actor's parameters as shipped on ``/fleet/actor_parameters``."""

    version: int
    uav_id: int
    architecture: str
    values: np.ndarray  # float32, flat
    layout: Layout
    checksum: int
    env_digest: str = ""  # the learner's env section (qmacn_ros.interface.profile.env_digest)


def checksum(values: np.ndarray) -> int:
    """CRC-32 (zlib) of ``values`` as little-endian float32 bytes."""
    return zlib.crc32(np.ascontiguousarray(values, dtype="<f4").tobytes()) & 0xFFFFFFFF


def layout_from_fields(names: Sequence[str], ranks: Sequence[int], shape_dims: Sequence[int]) -> Layout:
    """Rebuild a :class:`Layout` from the message fields; inconsistent fields raise WRONG_SHAPE."""
    names = tuple(str(n) for n in names)
    ranks = [int(r) for r in ranks]
    dims = [int(d) for d in shape_dims]
    if len(names) != len(ranks):
        raise MalformedError(WRONG_SHAPE, f"{len(names)} names but {len(ranks)} ranks")
    if sum(ranks) != len(dims):
        raise MalformedError(WRONG_SHAPE, f"ranks sum to {sum(ranks)} but {len(dims)} shape_dims given")
    shapes, i = [], 0
    for r in ranks:
        shapes.append(tuple(dims[i : i + r]))
        i += r
    return Layout(names, tuple(shapes))


def validate(packet: ParameterPacket, uav_id: int, architecture: str, layout: Layout) -> np.ndarray:
    """Check ``packet`` against the receiving actor; returns its values or raises MalformedError."""
    if packet.uav_id != uav_id:
        raise MalformedError(WRONG_UAV, f"packet is for UAV {packet.uav_id}, this actor is {uav_id}")
    if packet.architecture != architecture:
        raise MalformedError(
            WRONG_ARCHITECTURE, f"packet architecture {packet.architecture!r} != {architecture!r}"
        )
    if packet.layout != layout:
        raise MalformedError(WRONG_SHAPE, f"tensor layout {packet.layout} != {layout}")
    values = np.asarray(packet.values, dtype=np.float32).reshape(-1)
    if values.size != layout.size:
        raise MalformedError(WRONG_LENGTH, f"{values.size} values, the network has {layout.size}")
    if checksum(values) != packet.checksum:
        raise MalformedError(
            WRONG_CHECKSUM, f"CRC-32 {checksum(values):#010x} != announced {packet.checksum:#010x}"
        )
    if not np.all(np.isfinite(values)):
        raise MalformedError(NOT_FINITE, "values contain NaN or infinity")
    return values
